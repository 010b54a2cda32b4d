// `jointpred launch --nproc N [--nnodes M --node-rank R --master-addr A --master-port P] -- CMD...`:
// starts N ranks of `jointpred CMD...` on this machine with torchrun's variables (RANK,
// WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT) and watches them. When a
// rank fails (a non-zero exit or a signal) the others get SIGTERM, then SIGKILL after a grace
// period, and launch exits non-zero naming that rank. SIGINT/SIGTERM to launch go to every rank.
// Children die with launch (PR_SET_PDEATHSIG), so a killed launcher leaves no orphans.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "jp/cli/command.h"
#include "jp/core/log.h"

extern char** environ;

namespace jp::cli {

namespace {

struct LaunchOptions {
  int nproc = 1;
  int nnodes = 1;
  int node_rank = 0;
  std::string master_addr = "127.0.0.1";
  int master_port = 0;  // 0: a free port of this machine (one node only)
  double grace_s = 10;  // SIGTERM -> SIGKILL
  std::vector<std::string> command;  // the jointpred subcommand and its arguments
};

volatile sig_atomic_t g_stop_signal = 0;
void on_stop_signal(int signal_number) { g_stop_signal = signal_number; }

// A port that was free a moment ago (the kernel picks it; the ranks bind it right after).
int free_port() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw CommandError(std::string("launch: socket: ") + std::strerror(errno));
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = 0;
  socklen_t len = sizeof(addr);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0 ||
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len) != 0) {
    const std::string cause = std::strerror(errno);
    ::close(fd);
    throw CommandError("launch: cannot find a free port: " + cause);
  }
  ::close(fd);
  return ntohs(addr.sin_port);
}

bool is_rank_variable(const char* entry) {
  for (const char* name : {"RANK=", "WORLD_SIZE=", "LOCAL_RANK=", "LOCAL_WORLD_SIZE=",
                           "MASTER_ADDR=", "MASTER_PORT=", "GROUP_RANK="}) {
    if (std::strncmp(entry, name, std::strlen(name)) == 0) return true;
  }
  return false;
}

std::string describe(int status) {
  if (WIFEXITED(status)) return "exited with status " + std::to_string(WEXITSTATUS(status));
  if (WIFSIGNALED(status)) {
    return "was killed by signal " + std::to_string(WTERMSIG(status)) + " (" +
           strsignal(WTERMSIG(status)) + ")";
  }
  return "stopped";
}

int run_launch(const LaunchOptions& options, const std::string& log_level) {
  if (options.command.empty()) {
    throw CommandError("launch: no command (write it after --, e.g. launch --nproc 2 -- train ...)");
  }
  if (options.command.front() == "launch") throw CommandError("launch: cannot launch launch");
  if (options.node_rank >= options.nnodes) {
    throw CommandError("launch: --node-rank " + std::to_string(options.node_rank) +
                       " is not below --nnodes " + std::to_string(options.nnodes));
  }
  if (options.nnodes > 1 && options.master_port == 0) {
    throw CommandError("launch: --master-port is required with --nnodes > 1");
  }
  if (options.nnodes > 1 && (options.master_addr == "localhost" ||
                             options.master_addr.rfind("127.", 0) == 0)) {
    throw CommandError("launch: --master-addr must be the address of rank 0's machine with "
                       "--nnodes > 1, not " + options.master_addr);
  }
  const int port = options.master_port > 0 ? options.master_port : free_port();
  const int world_size = options.nnodes * options.nproc;

  // Everything the children need is built before fork (only exec follows it there).
  std::vector<std::string> args = {"jointpred"};
  if (!log_level.empty()) {
    args.push_back("--log-level");
    args.push_back(log_level);
  }
  args.insert(args.end(), options.command.begin(), options.command.end());
  std::vector<char*> argv;
  for (auto& arg : args) argv.push_back(arg.data());
  argv.push_back(nullptr);
  std::vector<std::string> base_env;
  for (char** entry = environ; *entry != nullptr; ++entry) {
    if (!is_rank_variable(*entry)) base_env.emplace_back(*entry);
  }

  struct sigaction action{};
  action.sa_handler = on_stop_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  const pid_t launcher = ::getpid();
  std::vector<pid_t> pids(static_cast<size_t>(options.nproc), -1);
  std::vector<bool> running(static_cast<size_t>(options.nproc), false);
  auto stop_all = [&](int signal_number) {
    for (size_t i = 0; i < pids.size(); ++i) {
      if (running[i]) ::kill(pids[i], signal_number);
    }
  };
  for (int local = 0; local < options.nproc; ++local) {
    const int rank = options.node_rank * options.nproc + local;
    std::vector<std::string> env = base_env;
    env.push_back("RANK=" + std::to_string(rank));
    env.push_back("GROUP_RANK=" + std::to_string(options.node_rank));
    env.push_back("WORLD_SIZE=" + std::to_string(world_size));
    env.push_back("LOCAL_RANK=" + std::to_string(local));
    env.push_back("LOCAL_WORLD_SIZE=" + std::to_string(options.nproc));
    env.push_back("MASTER_ADDR=" + options.master_addr);
    env.push_back("MASTER_PORT=" + std::to_string(port));
    std::vector<char*> envp;
    for (auto& entry : env) envp.push_back(entry.data());
    envp.push_back(nullptr);

    const pid_t pid = ::fork();
    if (pid < 0) {
      const std::string cause = std::strerror(errno);
      stop_all(SIGKILL);
      throw CommandError("launch: cannot start rank " + std::to_string(rank) + ": " + cause);
    }
    if (pid == 0) {
      ::prctl(PR_SET_PDEATHSIG, SIGTERM);
      if (::getppid() != launcher) ::_exit(1);  // launch died before prctl
      ::execve("/proc/self/exe", argv.data(), envp.data());
      ::_exit(127);
    }
    pids[static_cast<size_t>(local)] = pid;
    running[static_cast<size_t>(local)] = true;
    log::info("launch: rank {} of {} is pid {}", rank, world_size, pid);
  }

  std::optional<std::string> failure;
  bool signalled = false;
  std::optional<std::chrono::steady_clock::time_point> kill_at;
  int alive = options.nproc;
  while (alive > 0) {
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid > 0) {
      size_t local = 0;
      while (local < pids.size() && pids[local] != pid) ++local;
      if (local == pids.size()) continue;
      running[local] = false;
      --alive;
      const bool ok = WIFEXITED(status) && WEXITSTATUS(status) == 0;
      if (!ok && !failure && !signalled) {
        const int rank = options.node_rank * options.nproc + static_cast<int>(local);
        failure = "rank " + std::to_string(rank) + " (pid " + std::to_string(pid) + ") " +
                  describe(status);
        if (alive > 0) {
          log::error("launch: {}; stopping the other ranks", *failure);
          stop_all(SIGTERM);
          kill_at = std::chrono::steady_clock::now() +
                    std::chrono::milliseconds(static_cast<int64_t>(options.grace_s * 1000));
        }
      }
      continue;
    }
    if (pid < 0 && errno != EINTR) break;  // ECHILD: none left to wait for
    if (g_stop_signal != 0 && !signalled) {
      signalled = true;
      stop_all(g_stop_signal == SIGINT ? SIGINT : SIGTERM);
      kill_at = std::chrono::steady_clock::now() +
                std::chrono::milliseconds(static_cast<int64_t>(options.grace_s * 1000));
    }
    if (kill_at && std::chrono::steady_clock::now() >= *kill_at) {
      stop_all(SIGKILL);
      kill_at.reset();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  if (signalled) {
    throw CommandError("launch: interrupted by signal " + std::to_string(g_stop_signal) +
                       "; stopped every rank");
  }
  if (failure) throw CommandError("launch: " + *failure + "; stopped the other ranks");
  return 0;
}

}  // namespace

Command add_launch_command(CLI::App& root) {
  auto options = std::make_shared<LaunchOptions>();
  CLI::App* app = root.add_subcommand(
      "launch", "run N data-parallel ranks of a command on this machine (like torchrun)");
  app->add_option("--nproc", options->nproc, "ranks on this machine")
      ->check(CLI::Range(1, 1024));
  app->add_option("--nnodes", options->nnodes, "machines taking part (each runs launch)")
      ->check(CLI::Range(1, 65536));
  app->add_option("--node-rank", options->node_rank, "this machine's index, 0 .. nnodes-1")
      ->check(CLI::NonNegativeNumber);
  app->add_option("--master-addr", options->master_addr, "address of the machine of rank 0");
  app->add_option("--master-port", options->master_port, "its rendezvous port (0: a free one)")
      ->check(CLI::Range(0, 65535));
  app->add_option("--grace", options->grace_s,
                  "seconds between SIGTERM and SIGKILL when stopping the ranks")
      ->check(CLI::NonNegativeNumber);
  app->add_option("command", options->command, "the jointpred command after --, e.g. train ...")
      ->required();
  CLI::Option* log_level = root.get_option("--log-level");
  return {app, [options, log_level] {
            return run_launch(*options, log_level->count() > 0 ? log_level->as<std::string>() : "");
          }};
}

}  // namespace jp::cli
