// Progress and cancellation for long jobs. The core never prints: a job reports through this
// object and checks cancelled() at safe points; the CLI prints a progress line, the UI a bar.
#pragma once
#include <atomic>
#include <string>

namespace weft {

class Progress {
 public:
  virtual ~Progress() = default;
  // `fraction` in [0, 1] of the current phase (negative = unknown); `message` is one short line.
  virtual void report(const std::string& /*phase*/, double /*fraction*/, const std::string& /*message*/) {}
  void cancel() { m_cancelled.store(true); }
  bool cancelled() const { return m_cancelled.load(); }

 private:
  std::atomic<bool> m_cancelled{false};
};

// Thrown by a job that noticed cancelled(); callers save what they have.
struct Cancelled : std::exception {
  const char* what() const noexcept override { return "cancelled"; }
};

}  // namespace weft
