#pragma once
// SIGINT / SIGTERM as an exception at safe points (docs/regrun.md "Interruption and resume").
//
// A CLI calls install_interrupt_handlers() first thing in main(). The handlers only record the
// signal (async-signal-safe: one lock-free atomic) and restore the default actions, so a second
// signal kills at once. Long loops call check_interrupted() at safe points (per view, per
// problem, per method, per file written); it throws Interrupted, which unwinds through the RAII
// guards that remove temporary folders up to main(), which returns exit_code() (130 / 143).
#include <string>

namespace synthreg {

/// Thrown by check_interrupted() after SIGINT or SIGTERM.
///
/// Deliberately neither a synthreg::Error nor a std::exception: the catch sites that turn a
/// failure into data (a problem's `failed` status in regrun, a reader issue in regeval, a view
/// without a cloud) catch std::exception, and an interruption must pass through all of them.
/// `catch (...)` blocks that clean up and rethrow are fine. oneTBB carries it out of
/// parallel_for like any other exception (the remaining iterations are cancelled, the running
/// ones finish).
class Interrupted {
 public:
  explicit Interrupted(int signo) noexcept : signal_(signo) {}
  [[nodiscard]] int signal() const noexcept { return signal_; }
  /// The shell's convention for "terminated by signal N": 128 + N (130 for SIGINT, 143 for SIGTERM).
  [[nodiscard]] int exit_code() const noexcept { return 128 + signal_; }
  /// "interrupted (SIGINT)".
  [[nodiscard]] std::string what() const;

 private:
  int signal_;
};

/// Installs the SIGINT and SIGTERM handlers (idempotent). A signal that the parent left ignored
/// (SIG_IGN, e.g. `nohup`-style launchers for SIGINT) stays ignored.
void install_interrupt_handlers() noexcept;

/// The first signal received (SIGINT, SIGTERM), 0 if none.
[[nodiscard]] int interrupt_signal() noexcept;
[[nodiscard]] inline bool interrupted() noexcept { return interrupt_signal() != 0; }

/// Throws Interrupted if a signal arrived. Cheap (one relaxed atomic load): call it freely.
void check_interrupted();

/// Behaves as if `signo` had arrived (for tests and embedding programs); 0 clears the request.
void request_interrupt(int signo) noexcept;

}  // namespace synthreg
