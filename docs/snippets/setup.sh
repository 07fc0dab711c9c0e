make demo    # installs into .venv, builds the C++ core, reproduces the paper's experiments into results/
make test    # installs into .venv, builds, runs the C++ (ctest) and Python (pytest) tests
