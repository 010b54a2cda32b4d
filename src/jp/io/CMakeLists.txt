jp_add_library(io
  SOURCES
    parquet_types.cpp
    thrift_compact_reader.cpp
    thrift_compact_writer.cpp
    rle_hybrid_decoder.cpp
    rle_hybrid_encoder.cpp
    compression.cpp
    utf8.cpp
    message_text.cpp
    parquet_metadata.cpp
    column.cpp
    plain_decoder.cpp
    column_chunk_decoder.cpp
    parquet_reader.cpp
    parquet_writer.cpp
    csv_format.cpp
    metadata_format.cpp
  PUBLIC_DEPS jp::core
  PRIVATE_DEPS PkgConfig::SNAPPY PkgConfig::ZSTD ZLIB::ZLIB)
