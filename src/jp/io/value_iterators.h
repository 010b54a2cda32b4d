// Random-access iterators that compute values on the fly, so that `vector::insert(end, first,
// last)` builds decoded values in one pass: resize() followed by stores would zero-fill the
// memory first, which costs as much as the decoding itself for scenario-sized pages.
#pragma once

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <iterator>

namespace jp::io {

// CRTP base: the arithmetic of an iterator over positions 0, 1, 2, ...
template <typename Derived>
class PositionIterator {
 public:
  using iterator_category = std::random_access_iterator_tag;
  using difference_type = std::ptrdiff_t;

  Derived& operator++() {
    ++position_;
    return self();
  }
  Derived operator++(int) {
    Derived copy = self();
    ++position_;
    return copy;
  }
  Derived& operator--() {
    --position_;
    return self();
  }
  Derived& operator+=(difference_type n) {
    position_ += n;
    return self();
  }
  Derived operator+(difference_type n) const {
    Derived copy = self();
    copy.position_ += n;
    return copy;
  }
  difference_type operator-(const Derived& other) const { return position_ - other.position_; }
  bool operator==(const Derived& other) const { return position_ == other.position_; }
  bool operator!=(const Derived& other) const { return position_ != other.position_; }
  bool operator<(const Derived& other) const { return position_ < other.position_; }

 protected:
  explicit PositionIterator(difference_type position) : position_(position) {}
  difference_type position_;

 private:
  Derived& self() { return static_cast<Derived&>(*this); }
  const Derived& self() const { return static_cast<const Derived&>(*this); }
};

// dictionary[indices[i]]; indices must already be range-checked.
template <typename T>
class GatherIterator : public PositionIterator<GatherIterator<T>> {
 public:
  using value_type = T;
  using pointer = const T*;
  using reference = T;
  GatherIterator(const T* dictionary, const uint32_t* indices, std::ptrdiff_t position)
      : PositionIterator<GatherIterator<T>>(position), dictionary_(dictionary), indices_(indices) {}
  T operator*() const { return dictionary_[indices_[this->position_]]; }

 private:
  const T* dictionary_;
  const uint32_t* indices_;
};

// The i-th little-endian T of an unaligned byte buffer.
template <typename T>
class LoadIterator : public PositionIterator<LoadIterator<T>> {
 public:
  using value_type = T;
  using pointer = const T*;
  using reference = T;
  LoadIterator(const uint8_t* bytes, std::ptrdiff_t position)
      : PositionIterator<LoadIterator<T>>(position), bytes_(bytes) {}
  T operator*() const {
    T value;
    std::memcpy(&value, bytes_ + this->position_ * static_cast<std::ptrdiff_t>(sizeof(T)),
                sizeof(T));
    return value;
  }

 private:
  const uint8_t* bytes_;
};

}  // namespace jp::io
