# serialize_format: the torch-free reader and writer of torch.save archives (zip layer, pickle
# opcodes with the allow-list, values with storage references); the fuzzer links it without
# LibTorch. serialize: tensors, state dicts and the checkpoint records on top of it.
jp_add_library(serialize_format
  SOURCES format/zip_archive.cpp format/pickle.cpp format/torch_archive.cpp
  PUBLIC_DEPS jp::core
  PRIVATE_DEPS ZLIB::ZLIB)
if(JP_WITH_TORCH)
  jp_add_library(serialize
    SOURCES tensor_value.cpp checkpoint.cpp file_digest.cpp
    PUBLIC_DEPS jp::serialize_format jp::core
    PRIVATE_DEPS OpenSSL::Crypto
    TORCH)
endif()
