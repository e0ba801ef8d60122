// Module placeholder so the library target exists; replaced as the module grows.
namespace shearrev {}
