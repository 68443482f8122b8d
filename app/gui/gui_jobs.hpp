// Background jobs of the desktop UI: design runs, graph generation, fabrication, the guide.
//
// A Job runs `work` on its own std::thread and is the weft::Progress the core reports to; the UI
// thread polls status() every frame (never blocks) and, once finished(), calls finish() to join
// and to run the closure the work returned (results are handed over on the UI thread only, so no
// UI state is shared with the worker). Cancel = Progress::cancel(); the core checks it at safe
// points and throws weft::Cancelled or returns early.
#pragma once
#include <atomic>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "weft/design_pipeline.hpp"
#include "weft/progress.hpp"

namespace weft::gui {

class Job : public Progress {
 public:
  using Apply = std::function<void()>;            // runs on the UI thread after success
  using Work = std::function<Apply(Job& job)>;  // runs on the worker thread

  Job(std::string title, Work work);
  ~Job() override;  // cancels and joins
  Job(const Job&) = delete;
  Job& operator=(const Job&) = delete;

  void report(const std::string& phase, double fraction, const std::string& message) override;

  struct Status {
    std::string phase, message;
    double fraction = -1;  // < 0: unknown
    double seconds = 0;    // since start
  };
  Status status() const;
  // Live trace for the plot: (seconds, value) of every "|g| <number>" a phase reported (stage I
  // reports its gradient norm this way): the plot's fallback before the first structured row.
  std::vector<std::pair<double, double>> trace() const;
  // Live convergence rows (DesignOptions::onIteration, called on the worker thread): addRow stores
  // one (thread-safe, at most 200000 kept), rows() copies them for the UI thread.
  void addRow(const ConvergenceRow& row);
  std::vector<ConvergenceRow> rows() const;
  size_t rowCount() const;
  const std::string& title() const { return m_title; }
  bool finished() const { return m_finished.load(); }

  enum class Outcome { Ok, Cancelled, Failed };
  // Joins (call once finished()); runs the apply closure on success. Never throws: an exception
  // from the apply closure becomes a Failed outcome.
  Outcome finish(std::string& message);

 private:
  std::string m_title;
  mutable std::mutex m_mutex;
  Status m_status;
  std::vector<std::pair<double, double>> m_trace;
  std::vector<ConvergenceRow> m_rows;
  double m_t0 = 0;
  std::atomic<bool> m_finished{false};
  Apply m_apply;
  Outcome m_outcome = Outcome::Ok;
  std::string m_error;
  std::thread m_thread;
};

// Runs this executable (/proc/self/exe) with `args` as a child process, stdout and stderr into
// `logPath`, polling `job` for cancellation (then SIGTERM). Throws std::runtime_error with the
// last log line when the child fails, weft::Cancelled when cancelled.
void runSelf(Job& job, const std::vector<std::string>& args, const std::string& logPath);

double nowSeconds();

}  // namespace weft::gui
