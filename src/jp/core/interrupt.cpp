#include "jp/core/interrupt.h"

#include <signal.h>

#include <atomic>

namespace jp {

namespace {

std::atomic<int> g_signal{0};

void on_signal(int signal) {
  g_signal.store(signal);
  // The next one ends the process the usual way.
  struct sigaction fallback = {};
  fallback.sa_handler = SIG_DFL;
  sigemptyset(&fallback.sa_mask);
  sigaction(signal, &fallback, nullptr);
}

}  // namespace

void install_interrupt_handler() {
  struct sigaction action = {};
  action.sa_handler = &on_signal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
}

int interrupt_signal() { return g_signal.load(std::memory_order_relaxed); }

}  // namespace jp
