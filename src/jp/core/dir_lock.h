// Exclusive writers of a folder: a run folder, a scene cache, a synthetic data set.
//
// DirLock::acquire(dir, what) creates `dir` if needed and takes flock(LOCK_EX | LOCK_NB) on
// `dir/.lock`. The lock is the kernel's: it is released when the last DirLock of the folder goes
// away and, whatever happens, when the process ends (also on kill -9), so a crash never leaves
// a folder locked. A second process that asks for the same folder gets an error at once (never
// waits), naming the folder and the process that holds it. Within one process, acquiring a
// folder that is already held shares the lock (a trainer inside `experiment` or `demo` may lock
// a run folder its caller locked already).
//
// Taking the lock (not sharing it) also runs remove_stale_temp_files(dir): the "<name>.tmp.<pid>"
// files that write_file_atomic left behind in a process that no longer runs (a kill between write
// and rename) go; a temp file of a live process is left alone.
#pragma once

#include <filesystem>
#include <memory>
#include <string>
#include <string_view>

#include "jp/core/status.h"

namespace jp {

class DirLock {
 public:
  DirLock() = default;
  // `what` names the writer in the refusal, e.g. "run folder", "scene cache".
  static Expected<DirLock> acquire(const std::filesystem::path& dir, std::string_view what);

  bool held() const { return static_cast<bool>(state_); }
  const std::filesystem::path& dir() const;

  struct State;

 private:
  std::shared_ptr<State> state_;
};

inline constexpr char kDirLockName[] = ".lock";

// Removes "<name>.tmp.<pid>" files in `dir` (not recursive) whose process has ended; returns how
// many were removed.
int remove_stale_temp_files(const std::filesystem::path& dir);

}  // namespace jp
