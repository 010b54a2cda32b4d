# A standalone project that uses an installed jointpred:
#   cmake -S examples/predict_scenario -B build-example -DCMAKE_PREFIX_PATH=<jointpred prefix>
#   cmake --build build-example && build-example/predict_scenario CKPT SCENARIO_DIR [OUT.json]
cmake_minimum_required(VERSION 3.18)
project(predict_scenario LANGUAGES C CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(jointpred 0.1 REQUIRED)
add_executable(predict_scenario main.cpp)
target_link_libraries(predict_scenario PRIVATE jointpred::predict)
