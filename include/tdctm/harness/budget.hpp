// The budget every solver polls (after OMPL's termination conditions): a wall-clock limit,
// an iteration or episode cap and Ctrl-C, combined; the first that fires stops the solver.
#pragma once
#include <chrono>
#include <functional>
#include <limits>
#include <string>

namespace tdctm::harness {

// Ctrl-C (SIGINT) and SIGTERM set a process-wide flag that every Budget sees.
void install_interrupt_handler();
bool interrupted();
// The exit code of a command that stopped because of it: 128 + the signal (130 for Ctrl-C,
// 143 for SIGTERM), the shell's convention.
int interrupt_exit_code();
void clear_interrupt();  // tests

class Budget {
 public:
  static constexpr double kNoTimeLimit = std::numeric_limits<double>::infinity();
  static constexpr long kNoCap = std::numeric_limits<long>::max();

  explicit Budget(double time_limit_s = kNoTimeLimit, long iteration_cap = kNoCap);

  // True when the time is up, the cap is reached (iterations_done >= cap), the user
  // interrupted, or the extra predicate says so.
  bool should_stop(long iterations_done = 0) const;
  // Which of the conditions fired, for the status message ("" when none).
  std::string reason(long iterations_done = 0) const;

  double elapsed_s() const;
  double time_limit_s() const { return time_limit_s_; }
  long iteration_cap() const { return iteration_cap_; }
  // Adds a condition (combined with OR).
  Budget& also(std::function<bool()> stop);

 private:
  std::chrono::steady_clock::time_point start_;
  double time_limit_s_;
  long iteration_cap_;
  std::function<bool()> extra_;
};

}  // namespace tdctm::harness
