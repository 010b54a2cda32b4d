jp_add_library(core
  SOURCES log.cpp file_util.cpp malloc_tuning.cpp progress.cpp threads.cpp
  PUBLIC_DEPS spdlog::spdlog Threads::Threads ${CMAKE_DL_LIBS})
