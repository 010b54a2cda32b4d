add_executable(jointpred
  main.cpp
  commands/inspect.cpp
  commands/parquet_cat.cpp
  commands/parquet_meta.cpp
  commands/synth.cpp
  commands/demo.cpp
  commands/launch.cpp)
target_include_directories(jointpred PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(jointpred PRIVATE jp::core jp::io jp::av2 jp::synth CLI11::CLI11 nlohmann_json::nlohmann_json jp_warnings)
set_target_properties(jointpred PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
if(JP_WITH_TORCH)
  target_sources(jointpred PRIVATE commands/preprocess.cpp commands/train.cpp
                                   commands/predict.cpp commands/eval.cpp commands/experiment.cpp
                                   commands/export.cpp)
  target_link_libraries(jointpred PRIVATE jp::data jp::models jp::serialize jp::train jp::predict jp::experiment)
  target_compile_definitions(jointpred PRIVATE JP_WITH_TORCH=1)
endif()
if(JP_WITH_RENDER)
  target_sources(jointpred PRIVATE commands/render.cpp commands/plot_run.cpp)
  target_link_libraries(jointpred PRIVATE jp::render)
  target_compile_definitions(jointpred PRIVATE JP_WITH_RENDER=1)
endif()
