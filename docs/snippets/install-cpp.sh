cmake -S . -B build/cpp -DMPIC_BUILD_PYTHON=OFF -DPython_EXECUTABLE=$PWD/.venv/bin/python && cmake --build build/cpp
cmake --install build/cpp --prefix /opt/mpic
cmake -S examples/installed -B build/consumer -DCMAKE_PREFIX_PATH=/opt/mpic && cmake --build build/consumer
