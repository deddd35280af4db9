#include "tdctm/harness/budget.hpp"

#include <atomic>
#include <csignal>

namespace tdctm::harness {

namespace {
std::atomic<bool> g_interrupted{false};
std::atomic<int> g_signal{0};
// The first signal asks the command to stop at the next safe point; a second one ends the
// process at once (what the first would have done without the handler).
extern "C" void on_signal(int sig) {
  if (g_interrupted.load()) {
    std::signal(sig, SIG_DFL);
    std::raise(sig);
    return;
  }
  g_signal.store(sig);
  g_interrupted.store(true);
}
}  // namespace

void install_interrupt_handler() {
  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
}
bool interrupted() { return g_interrupted.load(std::memory_order_relaxed); }
int interrupt_exit_code() {
  const int s = g_signal.load();
  return 128 + (s > 0 ? s : SIGINT);
}
void clear_interrupt() {
  g_interrupted.store(false);
  g_signal.store(0);
}

Budget::Budget(double time_limit_s, long iteration_cap)
    : start_(std::chrono::steady_clock::now()),
      time_limit_s_(time_limit_s),
      iteration_cap_(iteration_cap) {}

double Budget::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
}

std::string Budget::reason(long it) const {
  if (interrupted()) return "interrupted";
  if (it >= iteration_cap_) return "iteration cap " + std::to_string(iteration_cap_) + " reached";
  if (elapsed_s() >= time_limit_s_) return "time limit " + std::to_string(time_limit_s_) + " s reached";
  if (extra_ && extra_()) return "stop condition";
  return "";
}

bool Budget::should_stop(long it) const { return !reason(it).empty(); }

Budget& Budget::also(std::function<bool()> stop) {
  if (!extra_) {
    extra_ = std::move(stop);
  } else {
    extra_ = [a = std::move(extra_), b = std::move(stop)] { return a() || b(); };
  }
  return *this;
}

}  // namespace tdctm::harness
