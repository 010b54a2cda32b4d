// Graceful stop on SIGINT / SIGTERM for long-running commands (train, experiment, demo).
//
// install_interrupt_handler() makes the first SIGINT or SIGTERM only set a flag: the loops that
// call interrupt_signal() between steps stop there, and the command says which checkpoint is the
// last good one before it exits with 128 + the signal number (130 for Ctrl-C). The handler then
// falls back to the default, so a second signal ends the process at once.
#pragma once

namespace jp {

void install_interrupt_handler();
// 0 while no stop was asked for, else the signal number.
int interrupt_signal();

}  // namespace jp
