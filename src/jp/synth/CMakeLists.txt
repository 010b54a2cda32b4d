jp_add_library(synth
  SOURCES
    rng.cpp
    geometry.cpp
    road_layout.cpp
    lane_builder.cpp
    layout_common.cpp
    junction_layout.cpp
    merge_layout.cpp
    straight_layout.cpp
    lane_graph.cpp
    map_export.cpp
    behaviour.cpp
    traffic_sim.cpp
    traffic_spawn.cpp
    pedestrian_sim.cpp
    truth_checks.cpp
    observation.cpp
    generator.cpp
    dataset_writer.cpp
    interaction_label.cpp
    interaction_mode.cpp
    interaction_plan.cpp
    interaction_measure.cpp
  PUBLIC_DEPS jp::core jp::av2
  PRIVATE_DEPS nlohmann_json::nlohmann_json)
