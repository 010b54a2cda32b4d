#include "jp/core/dir_lock.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <map>
#include <mutex>

namespace jp {

namespace fs = std::filesystem;

struct DirLock::State {
  fs::path dir;
  fs::path key;  // canonical folder
  int fd = -1;
  ~State();
};

namespace {

std::mutex& registry_mutex() {
  static std::mutex mutex;
  return mutex;
}
// The folders this process holds, by canonical path (weak: the last DirLock releases).
std::map<fs::path, std::weak_ptr<DirLock::State>>& registry() {
  static std::map<fs::path, std::weak_ptr<DirLock::State>> held;
  return held;
}

std::string read_holder(int fd) {
  char buffer[256] = {};
  const ssize_t n = ::pread(fd, buffer, sizeof(buffer) - 1, 0);
  if (n <= 0) return "";
  std::string text(buffer, static_cast<size_t>(n));
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  return text;
}

std::string self_name() {
  std::ifstream comm("/proc/self/comm");
  std::string name;
  std::getline(comm, name);
  return name.empty() ? "jointpred" : name;
}

bool process_alive(long pid) {
  if (pid <= 0) return false;
  if (::kill(static_cast<pid_t>(pid), 0) == 0) return true;
  return errno == EPERM;  // exists, owned by someone else
}

}  // namespace

DirLock::State::~State() {
  if (fd >= 0) {
    ::flock(fd, LOCK_UN);
    ::close(fd);
  }
  std::lock_guard<std::mutex> guard(registry_mutex());
  auto found = registry().find(key);
  if (found != registry().end() && found->second.expired()) registry().erase(found);
}

const fs::path& DirLock::dir() const {
  static const fs::path empty;
  return state_ ? state_->dir : empty;
}

Expected<DirLock> DirLock::acquire(const fs::path& dir, std::string_view what) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return Error{dir.string() + ": cannot create " + std::string(what) + ": " + ec.message()};
  const fs::path key = fs::weakly_canonical(dir, ec);
  if (ec) return Error{dir.string() + ": " + ec.message()};

  std::lock_guard<std::mutex> guard(registry_mutex());
  if (auto found = registry().find(key); found != registry().end()) {
    if (auto shared = found->second.lock()) {
      DirLock lock;
      lock.state_ = std::move(shared);
      return lock;
    }
  }
  const fs::path file = dir / kDirLockName;
  const int fd = ::open(file.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    return Error{file.string() + ": cannot open the lock file: " + std::strerror(errno)};
  }
  if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
    const int error = errno;
    const std::string holder = read_holder(fd);
    ::close(fd);
    if (error == EWOULDBLOCK) {
      return Error{dir.string() + ": the " + std::string(what) +
                   " is being written by another process" +
                   (holder.empty() ? std::string() : " (" + holder + ")") +
                   "; wait for it to finish or choose another folder"};
    }
    return Error{file.string() + ": cannot lock: " + std::strerror(error)};
  }
  // Who holds it, for the refusal of the next writer (informative only).
  const std::string holder = "pid " + std::to_string(static_cast<long>(::getpid())) + " " + self_name();
  if (::ftruncate(fd, 0) == 0) {
    [[maybe_unused]] const ssize_t written = ::pwrite(fd, holder.data(), holder.size(), 0);
  }
  auto state = std::make_shared<State>();
  state->dir = dir;
  state->key = key;
  state->fd = fd;
  registry()[key] = state;
  // The folder's writer now: what a killed writer of it left behind goes.
  remove_stale_temp_files(dir);
  DirLock lock;
  lock.state_ = std::move(state);
  return lock;
}

int remove_stale_temp_files(const fs::path& dir) {
  std::error_code ec;
  int removed = 0;
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t mark = name.rfind(".tmp.");
    if (mark == std::string::npos || mark == 0) continue;
    const std::string digits = name.substr(mark + 5);
    if (digits.empty() || digits.size() > 10 ||
        digits.find_first_not_of("0123456789") != std::string::npos) {
      continue;
    }
    const long pid = std::stol(digits);
    if (pid == static_cast<long>(::getpid()) || process_alive(pid)) continue;
    std::error_code remove_ec;
    if (it->is_regular_file(remove_ec) && fs::remove(it->path(), remove_ec)) ++removed;
  }
  return removed;
}

}  // namespace jp
