#include "sim/neighbor_list.hpp"

#include <algorithm>
#include <cmath>

namespace shearrev::sim {

void enumerate_pairs_brute_force(std::span<const Vec3> positions, std::span<const double> radii,
                                 const LeesEdwardsBox& box, const NeighborCriterion& criterion,
                                 PairList& out) {
  out.clear();
  const auto n = static_cast<std::int32_t>(positions.size());
  for (std::int32_t i = 0; i < n; ++i) {
    for (std::int32_t j = i + 1; j < n; ++j) {
      const Vec3 r = box.separation(positions[i], positions[j]);
      const double rc = criterion.cutoff(radii[i], radii[j]);
      if (dot(r, r) < rc * rc) {
        out.first.push_back(i);
        out.second.push_back(j);
      }
    }
  }
}

void CellList::build(std::span<const Vec3> positions, std::span<const double> radii,
                     const LeesEdwardsBox& box, const NeighborCriterion& criterion, PairList& out) {
  const auto n = static_cast<std::int32_t>(positions.size());
  double a_max = 0.0;
  for (double a : radii) a_max = std::max(a_max, a);
  const double reach = criterion.cutoff(a_max, a_max);
  const int ncx = static_cast<int>(std::floor(box.lx() / reach));
  const int ncy = static_cast<int>(std::floor(box.ly() / reach));
  const int ncz = static_cast<int>(std::floor(box.lz() / reach));
  // The 27-cell stencil visits distinct cells only with at least 3 cells per direction (and
  // the LE-shifted layer needs one spare column); small boxes use the exact O(N^2) search.
  if (ncx < 4 || ncy < 3 || ncz < 3) {
    enumerate_pairs_brute_force(positions, radii, box, criterion, out);
    return;
  }
  const double wx = box.lx() / ncx;
  const double wy = box.ly() / ncy;
  const double wz = box.lz() / ncz;
  const int n_cells = ncx * ncy * ncz;
  wrapped_.resize(static_cast<std::size_t>(n));
  cell_of_.resize(static_cast<std::size_t>(n));
  cell_start_.assign(static_cast<std::size_t>(n_cells) + 1, 0);
  cell_particles_.resize(static_cast<std::size_t>(n));
  auto cell_index = [&](int cx, int cy, int cz) { return (cz * ncy + cy) * ncx + cx; };
  auto clamp_cell = [](double v, double w, int nc) {
    return std::clamp(static_cast<int>(v / w), 0, nc - 1);
  };
  for (std::int32_t p = 0; p < n; ++p) {
    const Vec3 w = box.wrap(positions[p]);
    wrapped_[p] = w;
    const int c =
        cell_index(clamp_cell(w.x, wx, ncx), clamp_cell(w.y, wy, ncy), clamp_cell(w.z, wz, ncz));
    cell_of_[p] = c;
    ++cell_start_[c + 1];
  }
  for (int c = 0; c < n_cells; ++c) cell_start_[c + 1] += cell_start_[c];
  scratch_.assign(cell_start_.begin(), cell_start_.end() - 1);
  for (std::int32_t p = 0; p < n; ++p) cell_particles_[scratch_[cell_of_[p]]++] = p;

  out.clear();
  for (std::int32_t i = 0; i < n; ++i) {
    const Vec3& pi = wrapped_[i];
    const int cy = clamp_cell(pi.y, wy, ncy);
    const int cz = clamp_cell(pi.z, wz, ncz);
    const std::size_t begin = out.second.size();
    for (int dz = -1; dz <= 1; ++dz) {
      int nz = cz + dz;
      double x_shifted = pi.x;
      // Looking through the top (bottom) face we see the lower (upper) layer displaced by
      // +shift (-shift): a particle j there appears at x_j + shift, so search around x_i - shift.
      if (nz >= ncz) {
        nz -= ncz;
        x_shifted -= box.shift();
      } else if (nz < 0) {
        nz += ncz;
        x_shifted += box.shift();
      }
      x_shifted -= box.lx() * std::floor(x_shifted / box.lx());
      const int cx = clamp_cell(x_shifted, wx, ncx);
      for (int dy = -1; dy <= 1; ++dy) {
        const int ny = (cy + dy + ncy) % ncy;
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = (cx + dx + ncx) % ncx;
          const int c = cell_index(nx, ny, nz);
          for (std::int32_t k = cell_start_[c]; k < cell_start_[c + 1]; ++k) {
            const std::int32_t j = cell_particles_[k];
            if (j <= i) continue;
            const Vec3 r = box.separation(pi, wrapped_[j]);
            const double rc = criterion.cutoff(radii[i], radii[j]);
            if (dot(r, r) < rc * rc) {
              out.first.push_back(i);
              out.second.push_back(j);
            }
          }
        }
      }
    }
    std::sort(out.second.begin() + static_cast<std::ptrdiff_t>(begin), out.second.end());
  }
}

}  // namespace shearrev::sim
