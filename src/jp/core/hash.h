// FNV-1a (64-bit): a fast, stable, non-cryptographic hash for checksums and fingerprints
// (the scene cache's index, the configuration of the ranks of a training run).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string_view>

namespace jp {

inline uint64_t fnv1a(const uint8_t* data, size_t size) {
  uint64_t h = 14695981039346656037ull;
  for (size_t i = 0; i < size; ++i) {
    h ^= data[i];
    h *= 1099511628211ull;
  }
  return h;
}

inline uint64_t fnv1a(std::string_view text) {
  return fnv1a(reinterpret_cast<const uint8_t*>(text.data()), text.size());
}

}  // namespace jp
