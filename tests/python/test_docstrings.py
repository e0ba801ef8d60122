"""Every public function, class and method of the module says what it does."""
import inspect

import shearrev


def documented(obj):
    """pybind11 starts a function's docstring with its signature `name(...) -> ...`; a
    docstring is more than that."""
    name = getattr(obj, "__name__", None)
    lines = [line for line in (obj.__doc__ or "").splitlines() if line.strip()]
    if name:
        lines = [line for line in lines if not line.startswith(name + "(")
                 and not line.startswith("Overloaded function")]
    return bool(lines)


def public_callables():
    for name, obj in vars(shearrev).items():
        if name.startswith("_"):
            continue
        if inspect.isclass(obj):
            yield name, obj
            for attr, member in vars(obj).items():
                if attr.startswith("_") and attr != "__init__":
                    continue
                if attr == "__init__" and not hasattr(member, "__doc__"):
                    continue
                yield f"{name}.{attr}", member
        elif callable(obj):
            yield name, obj


def test_every_public_function_class_and_method_has_a_docstring():
    missing = [name for name, obj in public_callables() if not documented(obj)]
    assert not missing, f"without a docstring: {missing}"


def test_docstrings_of_functions_taking_quantities_state_their_units():
    for name in ("read", "calibrate", "reversal", "eta0_fit", "master_curve", "onset_fit",
                 "simulate", "synth_reversal"):
        doc = getattr(shearrev, name).__doc__
        assert "[" in doc or "SI" in doc, f"{name}: no unit stated"
