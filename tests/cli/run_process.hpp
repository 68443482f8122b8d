// Runs the weft executable (or any program) as a child process for the CLI tests: argv without a
// shell, stdout/stderr captured to files, stdin from /dev/null, a wall-clock timeout (SIGKILL),
// an optional hook run in the child before exec (setrlimit, signal dispositions), and asynchronous
// children that a test can signal mid-run (fault tests). Every wall-clock limit is multiplied by
// timeScale(): 1 in a normal build, more in a sanitizer build (ASan + UBSan run weft ~10x slower).
#pragma once
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

namespace weft::test {

// Factor for the tests' wall-clock limits (timeouts, "within N s" checks): the environment variable
// WEFT_TEST_TIME_SCALE when set to a positive number, else the compile definition of the same name
// (tests/CMakeLists.txt sets it in -DWEFT_SANITIZE=ON builds), else 1.
inline double timeScale() {
  static const double scale = [] {
    if (const char* e = std::getenv("WEFT_TEST_TIME_SCALE")) {
      char* end = nullptr;
      double v = std::strtod(e, &end);
      if (end != e && std::isfinite(v) && v > 0) return v;
    }
#ifdef WEFT_TEST_TIME_SCALE
    return double(WEFT_TEST_TIME_SCALE);
#else
    return 1.0;
#endif
  }();
  return scale;
}

struct ProcResult {
  int exitCode = -1;      // exit status, or -1 when killed by a signal
  int signal = 0;         // the terminating signal, 0 if it exited
  bool timedOut = false;  // killed by the timeout
  std::string out, err;
  double seconds = 0;
};

struct ProcOptions {
  double timeoutSeconds = 60;         // wall clock, multiplied by timeScale()
  std::string cwd;                    // empty = inherit
  std::function<void()> inChild;      // runs in the child after fork, before exec
  std::vector<std::string> extraEnv;  // "NAME=value" added to the environment
};

inline std::string slurpFile(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

class ChildProcess {
 public:
  ChildProcess(const std::vector<std::string>& argv, const ProcOptions& opts = {}) : m_opts(opts) {
    static int counter = 0;
    auto base = std::filesystem::temp_directory_path() /
                ("weft-proc-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
    m_outPath = base.string() + ".out";
    m_errPath = base.string() + ".err";
    m_start = std::chrono::steady_clock::now();
    m_pid = ::fork();
    if (m_pid == 0) {
      int in = ::open("/dev/null", O_RDONLY);
      int out = ::open(m_outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      int err = ::open(m_errPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (in < 0 || out < 0 || err < 0) ::_exit(126);
      ::dup2(in, 0);
      ::dup2(out, 1);
      ::dup2(err, 2);
      ::setpgid(0, 0);
      if (!opts.cwd.empty() && ::chdir(opts.cwd.c_str()) != 0) ::_exit(126);
      for (const auto& e : opts.extraEnv) ::putenv(const_cast<char*>(e.c_str()));
      if (opts.inChild) opts.inChild();
      std::vector<char*> args;
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      ::_exit(127);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  ~ChildProcess() {
    if (m_pid > 0 && !m_done) {
      ::kill(m_pid, SIGKILL);
      int st;
      ::waitpid(m_pid, &st, 0);
    }
    std::error_code ec;
    std::filesystem::remove(m_outPath, ec);
    std::filesystem::remove(m_errPath, ec);
  }

  pid_t pid() const { return m_pid; }
  double elapsed() const {
    return std::chrono::duration<double>(std::chrono::steady_clock::now() - m_start).count();
  }
  void sendSignal(int sig) { if (m_pid > 0 && !m_done) ::kill(m_pid, sig); }
  // True while the child runs (reaps it when it has ended).
  bool running() {
    if (m_done) return false;
    int st = 0;
    pid_t r = ::waitpid(m_pid, &st, WNOHANG);
    if (r == m_pid) finish(st);
    return !m_done;
  }
  // Waits (up to timeoutSeconds x timeScale(), then SIGKILL) and returns the outcome.
  ProcResult wait() {
    while (running()) {
      if (elapsed() > m_opts.timeoutSeconds * timeScale()) {
        ::kill(m_pid, SIGKILL);
        m_result.timedOut = true;
        int st = 0;
        ::waitpid(m_pid, &st, 0);
        finish(st);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    m_result.out = slurpFile(m_outPath);
    m_result.err = slurpFile(m_errPath);
    return m_result;
  }

 private:
  void finish(int st) {
    m_done = true;
    m_result.seconds = elapsed();
    if (WIFEXITED(st)) m_result.exitCode = WEXITSTATUS(st);
    if (WIFSIGNALED(st)) m_result.signal = WTERMSIG(st);
  }
  ProcOptions m_opts;
  std::string m_outPath, m_errPath;
  std::chrono::steady_clock::time_point m_start;
  pid_t m_pid = -1;
  bool m_done = false;
  ProcResult m_result;
};

inline ProcResult runProcess(const std::vector<std::string>& argv, const ProcOptions& opts = {}) {
  ChildProcess c(argv, opts);
  return c.wait();
}

inline int countLines(const std::string& s) {
  int n = 0;
  for (char c : s) n += c == '\n';
  if (!s.empty() && s.back() != '\n') ++n;
  return n;
}

// Regular files under `dir` (recursively), including hidden temporaries; empty if `dir` is absent.
inline std::vector<std::string> filesUnder(const std::filesystem::path& dir) {
  std::vector<std::string> out;
  std::error_code ec;
  if (!std::filesystem::exists(dir, ec)) return out;
  for (auto it = std::filesystem::recursive_directory_iterator(dir, ec);
       it != std::filesystem::recursive_directory_iterator(); it.increment(ec))
    if (it->is_regular_file(ec)) out.push_back(it->path().string());
  return out;
}

}  // namespace weft::test
