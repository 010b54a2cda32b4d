jp_add_library(core
  SOURCES log.cpp file_util.cpp progress.cpp
  PUBLIC_DEPS spdlog::spdlog Threads::Threads)
