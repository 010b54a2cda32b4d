// DirLock: one writer per folder across processes, released by the kernel on any exit (also
// kill -9), shared within a process; stale temp files of dead writers removed.
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "jp/core/dir_lock.h"
#include "jp/core/file_util.h"
#include "support/shared_dir.h"

namespace jp {
namespace {

namespace fs = std::filesystem;

// A child process that holds `dir` until killed; returns its pid once the lock is held.
pid_t hold_in_child(const fs::path& dir) {
  int ready[2];
  EXPECT_EQ(::pipe(ready), 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::close(ready[0]);
    auto lock = DirLock::acquire(dir, "run folder");
    const char byte = lock ? 'y' : 'n';
    [[maybe_unused]] auto written = ::write(ready[1], &byte, 1);
    for (;;) ::pause();
  }
  ::close(ready[1]);
  char byte = 0;
  EXPECT_EQ(::read(ready[0], &byte, 1), 1);
  ::close(ready[0]);
  EXPECT_EQ(byte, 'y');
  return pid;
}

TEST(DirLock, ASecondProcessIsRefusedUntilTheFirstEndsEvenByKill9) {
  const fs::path dir = testing::make_temp_dir("jp-lock") / "run";
  const pid_t child = hold_in_child(dir);
  auto refused = DirLock::acquire(dir, "run folder");
  ASSERT_FALSE(refused);
  EXPECT_EQ(refused.error().find(dir.string() +
                                 ": the run folder is being written by another process (pid " +
                                 std::to_string(child) + " "),
            0u)
      << refused.error();
  EXPECT_NE(refused.error().find("; wait for it to finish or choose another folder"),
            std::string::npos);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  auto taken = DirLock::acquire(dir, "run folder");
  ASSERT_TRUE(taken) << taken.error();
  EXPECT_TRUE(taken->held());
}

// Whether a separate program (util-linux flock, a fresh process that inherits nothing) can take
// the folder's lock now.
bool another_program_can_lock(const fs::path& dir) {
  const std::string command = "flock -n -E 7 " + (dir / kDirLockName).string() + " true";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

TEST(DirLock, OneProcessSharesItsLockAndReleasesWithTheLastHolder) {
  const fs::path dir = testing::make_temp_dir("jp-lock") / "cache";
  {
    auto outer = DirLock::acquire(dir, "experiment folder");
    ASSERT_TRUE(outer);
    {
      auto inner = DirLock::acquire(dir / ".", "run folder");  // the same folder, spelled otherwise
      ASSERT_TRUE(inner) << inner.error();
      EXPECT_FALSE(another_program_can_lock(dir));
    }
    EXPECT_FALSE(another_program_can_lock(dir)) << "still held by the outer lock";
  }
  EXPECT_TRUE(another_program_can_lock(dir)) << "released when the last holder went away";
  // And the other way round: a folder another program holds is refused here.
  const pid_t holder = ::fork();
  if (holder == 0) {
    ::execlp("flock", "flock", "-o", (dir / kDirLockName).c_str(), "sleep", "5", nullptr);
    ::_exit(127);
  }
  for (int i = 0; i < 200 && another_program_can_lock(dir); ++i) ::usleep(10000);
  auto refused = DirLock::acquire(dir, "scene cache");
  EXPECT_FALSE(refused);
  ::kill(holder, SIGKILL);
  ::waitpid(holder, nullptr, 0);
}

TEST(DirLock, StaleTempFilesOfDeadProcessesAreRemoved) {
  const fs::path dir = testing::make_temp_dir("jp-lock");
  // A process that has ended: a child that exited.
  const pid_t dead = ::fork();
  if (dead == 0) ::_exit(0);
  ::waitpid(dead, nullptr, 0);
  ASSERT_TRUE(write_file_atomic(dir / ("a.json.tmp." + std::to_string(dead)), "x"));
  ASSERT_TRUE(write_file_atomic(dir / ("b.json.tmp." + std::to_string(::getpid())), "x"));
  ASSERT_TRUE(write_file_atomic(dir / "c.tmp.notapid", "x"));
  ASSERT_TRUE(write_file_atomic(dir / "d.json", "x"));
  EXPECT_EQ(remove_stale_temp_files(dir), 1);
  EXPECT_FALSE(fs::exists(dir / ("a.json.tmp." + std::to_string(dead))));
  EXPECT_TRUE(fs::exists(dir / ("b.json.tmp." + std::to_string(::getpid()))));
  EXPECT_TRUE(fs::exists(dir / "c.tmp.notapid"));
  EXPECT_TRUE(fs::exists(dir / "d.json"));
}

TEST(DirLock, AnUncreatableFolderIsAnError) {
  const fs::path file = testing::make_temp_dir("jp-lock") / "file";
  ASSERT_TRUE(write_file_atomic(file, "x"));
  auto lock = DirLock::acquire(file / "sub", "run folder");
  ASSERT_FALSE(lock);
  EXPECT_NE(lock.error().find("cannot create run folder"), std::string::npos) << lock.error();
}

}  // namespace
}  // namespace jp
