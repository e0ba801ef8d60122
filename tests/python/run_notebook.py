"""Executes a notebook with `jupyter nbconvert --execute` (ctest: python.example_notebook).

Usage: run_notebook.py NOTEBOOK OUTPUT_DIR. Exits 77 (ctest: skipped) when nbconvert or
ipykernel is not installed, unless SHEARREV_REQUIRE_NOTEBOOK=1, then fails. The kernel runs in
the notebook's folder, so its relative paths are those of a user who opens it there.
"""
import importlib.util
import os
import pathlib
import subprocess
import sys


def main():
    notebook, out_dir = pathlib.Path(sys.argv[1]), pathlib.Path(sys.argv[2])
    missing = [m for m in ("nbconvert", "ipykernel") if importlib.util.find_spec(m) is None]
    if missing:
        message = f"{', '.join(missing)} not installed (python3 -m pip or apt: jupyter-nbconvert " \
                  f"python3-ipykernel)"
        if os.environ.get("SHEARREV_REQUIRE_NOTEBOOK") == "1":
            print(f"required: {message}", file=sys.stderr)
            return 1
        print(f"skipped: {message}")
        return 77
    out_dir.mkdir(parents=True, exist_ok=True)
    # ipykernel's debugger warns about frozen modules on every start; not our concern here.
    env = dict(os.environ, PYDEVD_DISABLE_FILE_VALIDATION="1")
    done = subprocess.run(
        [sys.executable, "-m", "nbconvert", "--to", "notebook", "--execute",
         "--ExecutePreprocessor.timeout=600", "--ExecutePreprocessor.kernel_name=python3",
         "--output-dir", str(out_dir), str(notebook)], env=env, check=False)
    return done.returncode


if __name__ == "__main__":
    sys.exit(main())
