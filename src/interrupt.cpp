#include "synthreg/interrupt.hpp"

#include <signal.h>

#include <atomic>
#include <string>

namespace synthreg {

namespace {

// Written from a signal handler: must be lock-free to be async-signal-safe.
std::atomic<int> g_signal{0};
static_assert(std::atomic<int>::is_always_lock_free);

std::atomic<bool> g_installed{false};

// Only async-signal-safe calls here: an atomic compare-exchange and sigaction.
extern "C" void on_interrupt(int signo) {
  int none = 0;
  g_signal.compare_exchange_strong(none, signo);
  // A second SIGINT or SIGTERM takes the default action (terminate) at once.
  struct sigaction dfl {};
  dfl.sa_handler = SIG_DFL;
  sigemptyset(&dfl.sa_mask);
  sigaction(SIGINT, &dfl, nullptr);
  sigaction(SIGTERM, &dfl, nullptr);
}

}  // namespace

std::string Interrupted::what() const {
  const std::string name = signal_ == SIGINT ? "SIGINT" : signal_ == SIGTERM ? "SIGTERM" : "signal " + std::to_string(signal_);
  return "interrupted (" + name + ")";
}

void install_interrupt_handlers() noexcept {
  if (g_installed.exchange(true)) return;
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sigaddset(&sa.sa_mask, SIGINT);
  sigaddset(&sa.sa_mask, SIGTERM);
  sa.sa_flags = SA_RESTART;  // blocking calls on other threads carry on; the flag is polled
  for (const int signo : {SIGINT, SIGTERM}) {
    struct sigaction old {};
    if (sigaction(signo, nullptr, &old) == 0 && old.sa_handler == SIG_IGN) continue;
    sigaction(signo, &sa, nullptr);
  }
}

int interrupt_signal() noexcept { return g_signal.load(std::memory_order_relaxed); }

void check_interrupted() {
  if (const int signo = interrupt_signal()) throw Interrupted(signo);
}

void request_interrupt(int signo) noexcept { g_signal.store(signo); }

}  // namespace synthreg
