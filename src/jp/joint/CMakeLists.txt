jp_add_library(joint
  SOURCES recombination.cpp
  PUBLIC_DEPS jp::core jp::eval)
