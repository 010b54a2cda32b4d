jp_add_library(predict
  SOURCES predictor.cpp session.cpp predict_dataset.cpp
  PUBLIC_DEPS jp::models jp::serialize jp::joint jp::eval jp::data
  TORCH)
