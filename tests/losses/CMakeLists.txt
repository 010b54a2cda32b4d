jp_add_test(losses_test SOURCES simpl_loss_test.cpp
  DEPS jp::losses jp::train nlohmann_json::nlohmann_json LABELS data TORCH)
jp_add_test(scene_loss_test SOURCES scene_loss_test.cpp DEPS jp::losses LABELS unit TORCH)
