jp_add_library(predict
  SOURCES predictor.cpp predict_dataset.cpp
  PUBLIC_DEPS jp::train jp::joint jp::eval jp::data
  TORCH)
