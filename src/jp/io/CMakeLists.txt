jp_add_library(io
  SOURCES parquet_types.cpp parquet_reader.cpp parquet_writer.cpp
  PUBLIC_DEPS jp::core
  PRIVATE_DEPS PkgConfig::SNAPPY PkgConfig::ZSTD ZLIB::ZLIB)
