jp_add_library(core
  SOURCES log.cpp config_registry.cpp dir_lock.cpp file_util.cpp interrupt.cpp malloc_tuning.cpp progress.cpp threads.cpp
  PUBLIC_DEPS spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS}
  PRIVATE_DEPS yaml-cpp)
