#include "jp/core/file_util.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <memory>

namespace jp {

namespace {

template <typename Buffer>
Expected<Buffer> read_into(const std::filesystem::path& path, uint64_t max_bytes) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status)) return Error{path.string() + ": no such file"};
  if (std::filesystem::is_directory(status)) return Error{path.string() + ": is a directory"};
  std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(path.c_str(), "rb"), &std::fclose);
  if (!file) return Error{path.string() + ": cannot open: " + std::strerror(errno)};
  if (std::fseek(file.get(), 0, SEEK_END) != 0) {
    return Error{path.string() + ": cannot seek: " + std::strerror(errno)};
  }
  const long size = std::ftell(file.get());
  if (size < 0) return Error{path.string() + ": cannot tell size: " + std::strerror(errno)};
  if (static_cast<uint64_t>(size) > max_bytes) {
    return Error{path.string() + ": file of " + std::to_string(size) + " bytes exceeds the limit of " +
                 std::to_string(max_bytes)};
  }
  std::rewind(file.get());
  Buffer buffer(static_cast<size_t>(size), 0);
  if (size > 0 && std::fread(buffer.data(), 1, buffer.size(), file.get()) != buffer.size()) {
    return Error{path.string() + ": short read"};
  }
  return buffer;
}

}  // namespace

Expected<std::vector<uint8_t>> read_file_bytes(const std::filesystem::path& path,
                                               uint64_t max_bytes) {
  return read_into<std::vector<uint8_t>>(path, max_bytes);
}

Expected<std::string> read_file_text(const std::filesystem::path& path, uint64_t max_bytes) {
  return read_into<std::string>(path, max_bytes);
}

Status write_file_atomic(const std::filesystem::path& path, std::span<const uint8_t> bytes) {
  const std::filesystem::path tmp =
      path.string() + ".tmp." + std::to_string(static_cast<long>(::getpid()));
  {
    std::unique_ptr<FILE, int (*)(FILE*)> file(std::fopen(tmp.c_str(), "wb"), &std::fclose);
    if (!file) return Status::error(path.string() + ": cannot create: " + std::strerror(errno));
    if (!bytes.empty() && std::fwrite(bytes.data(), 1, bytes.size(), file.get()) != bytes.size()) {
      std::remove(tmp.c_str());
      return Status::error(path.string() + ": write failed: " + std::strerror(errno));
    }
    if (std::fflush(file.get()) != 0 || ::fsync(::fileno(file.get())) != 0) {
      std::remove(tmp.c_str());
      return Status::error(path.string() + ": flush failed: " + std::strerror(errno));
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::remove(tmp.c_str());
    return Status::error(path.string() + ": rename failed: " + ec.message());
  }
  return Status::ok();
}

Status write_file_atomic(const std::filesystem::path& path, std::string_view text) {
  return write_file_atomic(
      path, std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(text.data()), text.size()));
}

}  // namespace jp
