// Background jobs (see gui_jobs.hpp).
#include "gui/gui_jobs.hpp"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <fstream>
#include <stdexcept>

#include "weft/errors.hpp"

extern char** environ;

namespace weft::gui {

double nowSeconds() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

Job::Job(std::string title, Work work) : m_title(std::move(title)), m_t0(nowSeconds()) {
  m_status.phase = m_title;
  m_thread = std::thread([this, work = std::move(work)] {
    try {
      m_apply = work(*this);
      m_outcome = Outcome::Ok;  // the work saw cancellation and returned what it has
    } catch (const Cancelled&) {
      m_outcome = Outcome::Cancelled;
    } catch (const std::exception& e) {
      m_outcome = Outcome::Failed;
      m_error = e.what();
    } catch (...) {
      m_outcome = Outcome::Failed;
      m_error = "unknown error";
    }
    m_finished.store(true);
  });
}

Job::~Job() {
  cancel();
  if (m_thread.joinable()) m_thread.join();
}

void Job::report(const std::string& phase, double fraction, const std::string& message) {
  std::lock_guard<std::mutex> lock(m_mutex);
  m_status.phase = phase;
  m_status.fraction = fraction;
  m_status.message = message;
  auto at = message.find("|g| ");
  if (at != std::string::npos) {
    char* end = nullptr;
    double v = std::strtod(message.c_str() + at + 4, &end);
    if (end != message.c_str() + at + 4 && v > 0 && m_trace.size() < 100000) m_trace.emplace_back(nowSeconds() - m_t0, v);
  }
}

std::vector<std::pair<double, double>> Job::trace() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_trace;
}

void Job::addRow(const ConvergenceRow& row) {
  std::lock_guard<std::mutex> lock(m_mutex);
  if (m_rows.size() < 200000) m_rows.push_back(row);
}

std::vector<ConvergenceRow> Job::rows() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_rows;
}

size_t Job::rowCount() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  return m_rows.size();
}

Job::Status Job::status() const {
  std::lock_guard<std::mutex> lock(m_mutex);
  Status s = m_status;
  s.seconds = nowSeconds() - m_t0;
  return s;
}

Job::Outcome Job::finish(std::string& message) {
  if (m_thread.joinable()) m_thread.join();
  message = m_error;
  if (m_outcome == Outcome::Ok && m_apply) {
    try {
      m_apply();
    } catch (const std::exception& e) {
      m_outcome = Outcome::Failed;
      message = e.what();
    }
  }
  return m_outcome;
}

void runSelf(Job& job, const std::vector<std::string>& args, const std::string& logPath) {
  char exe[4096];
  ssize_t n = ::readlink("/proc/self/exe", exe, sizeof exe - 1);
  if (n <= 0) throw std::runtime_error("cannot find the weft executable (/proc/self/exe)");
  exe[n] = 0;
  std::vector<std::string> argv = {"weft"};
  argv.insert(argv.end(), args.begin(), args.end());
  std::vector<char*> cargv;
  for (auto& a : argv) cargv.push_back(const_cast<char*>(a.c_str()));
  cargv.push_back(nullptr);

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, logPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  pid_t pid = 0;
  int rc = posix_spawn(&pid, exe, &actions, nullptr, cargv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) throw std::runtime_error("cannot start " + std::string(exe));

  int status = 0;
  for (;;) {
    pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (r < 0) throw std::runtime_error("lost the child process");
    if (job.cancelled()) {
      ::kill(pid, SIGTERM);
      ::waitpid(pid, &status, 0);
      throw Cancelled();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  std::ifstream in(logPath);
  std::string line, last;
  while (std::getline(in, line))
    if (!line.empty()) last = line;
  throw std::runtime_error(last.empty() ? "the child process failed" : last);
}

}  // namespace weft::gui
