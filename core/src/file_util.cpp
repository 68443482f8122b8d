// Atomic file writes and guarded reads (see weft/file_util.hpp).
#include "weft/file_util.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>

#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>

#include "weft/errors.hpp"

namespace weft {
namespace fs = std::filesystem;

std::string temporaryPathFor(const std::string& path) {
  static std::atomic<unsigned> counter{0};
  fs::path p(path);
  std::string name = "." + p.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-" +
                     std::to_string(counter++);
  return (p.parent_path() / name).string();
}

void discardTemporaryFile(const std::string& tmp) {
  std::error_code ec;
  fs::remove(tmp, ec);
}

void commitTemporaryFile(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    discardTemporaryFile(tmp);
    throw InputError(path, 0, "cannot write: " + ec.message());
  }
}

namespace {

// Writes `bytes` to a new temporary next to `path` (flushed and fsync'ed) and returns its name;
// throws InputError naming `path` (the temporary removed) on any failure.
std::string writeTemporary(const std::string& path, const std::string& bytes) {
  fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty() && !fs::is_directory(parent, ec))
    throw InputError(path, 0, "cannot write: folder " + parent.string() + " does not exist");
  if (fs::is_directory(path, ec)) throw InputError(path, 0, "cannot write: is a directory");
  std::string tmp = temporaryPathFor(path);
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw InputError(path, 0, std::string("cannot write: ") + std::strerror(errno));
  size_t n = bytes.empty() ? 0 : std::fwrite(bytes.data(), 1, bytes.size(), f);
  int err = (n != bytes.size()) ? errno : 0;
  if (std::fflush(f) != 0 && !err) err = errno;
  if (::fsync(fileno(f)) != 0 && !err && errno != EINVAL) err = errno;
  if (std::fclose(f) != 0 && !err) err = errno;
  if (err || n != bytes.size()) {
    discardTemporaryFile(tmp);
    throw InputError(path, 0,
                     std::string("cannot write: ") + std::strerror(err ? err : ENOSPC));
  }
  return tmp;
}

}  // namespace

void writeFileAtomically(const std::string& path, const std::string& bytes) {
  commitTemporaryFile(writeTemporary(path, bytes), path);
}

FileSetWriter::~FileSetWriter() {
  for (const auto& s : m_staged) discardTemporaryFile(s.first);
}

void FileSetWriter::add(const std::string& path, const std::string& bytes) {
  m_staged.emplace_back(writeTemporary(path, bytes), path);
}

void FileSetWriter::commit() {
  auto staged = std::move(m_staged);
  m_staged.clear();
  for (size_t k = 0; k < staged.size(); ++k) {
    try {
      commitTemporaryFile(staged[k].first, staged[k].second);
    } catch (...) {
      for (size_t j = k + 1; j < staged.size(); ++j) discardTemporaryFile(staged[j].first);
      throw;
    }
  }
}

void ensureOutputDir(const std::string& dir) {
  std::error_code ec;
  if (fs::exists(dir, ec) && !fs::is_directory(dir, ec))
    throw InputError(dir, 0, "output folder is an existing file");
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir, 0, "cannot create output folder: " + ec.message());
  if (::access(dir.c_str(), W_OK) != 0)
    throw InputError(dir, 0, "output folder is not writable");
  // Temporary files of killed weft processes (".NAME.tmp-PID-N" whose PID no longer runs).
  for (auto it = fs::directory_iterator(dir, ec); !ec && it != fs::directory_iterator(); it.increment(ec)) {
    const std::string name = it->path().filename().string();
    const size_t at = name.rfind(".tmp-");
    if (name.empty() || name[0] != '.' || at == std::string::npos) continue;
    const long pid = std::strtol(name.c_str() + at + 5, nullptr, 10);
    if (pid > 0 && pid != ::getpid() && ::kill(static_cast<pid_t>(pid), 0) != 0 && errno == ESRCH) {
      std::error_code rmEc;
      fs::remove(it->path(), rmEc);
    }
  }
}

std::string printable(const std::string& text) {
  std::string out;
  out.reserve(text.size());
  for (unsigned char c : text) {
    if (c == '\n') out += "\\n";
    else if (c == '\r') out += "\\r";
    else if (c == '\t') out += "\\t";
    else if (c < 32 || c == 127) {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", c);
      out += buf;
    } else {
      out += static_cast<char>(c);
    }
  }
  return out;
}

void requireRegularFile(const std::string& path) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (!fs::exists(st)) throw InputError(path, 0, "no such file");
  if (fs::is_directory(st)) throw InputError(path, 0, "is a directory, expected a file");
  if (!fs::is_regular_file(st)) {
    const char* kind = fs::is_fifo(st)             ? "a FIFO (named pipe)"
                       : fs::is_character_file(st) ? "a character device"
                       : fs::is_block_file(st)     ? "a block device"
                       : fs::is_socket(st)         ? "a socket"
                                                   : "a special file";
    throw InputError(path, 0, std::string("is ") + kind + ", expected a regular file");
  }
}

OutputDirLock::OutputDirLock(const std::string& dir) : m_path((fs::path(dir) / ".weft.lock").string()) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    int fd = ::open(m_path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw InputError(dir, 0, std::string("cannot create the lock file .weft.lock: ") + std::strerror(errno));
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      char buf[32] = {0};
      ssize_t n = ::pread(fd, buf, sizeof buf - 1, 0);
      ::close(fd);
      const long pid = n > 0 ? std::strtol(buf, nullptr, 10) : 0;
      throw InputError(dir, 0, "output folder in use by another weft run" +
                                   (pid > 0 ? " (PID " + std::to_string(pid) + ")" : std::string()) +
                                   "; wait for it to finish or use another --out");
    }
    // the holder may have removed the file between our open and flock: lock the file that is there
    struct stat a {}, b {};
    if (::fstat(fd, &a) != 0 || ::stat(m_path.c_str(), &b) != 0 || a.st_ino != b.st_ino || a.st_dev != b.st_dev) {
      ::close(fd);
      continue;
    }
    const std::string pid = std::to_string(::getpid()) + "\n";
    if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) != (ssize_t)pid.size()) {
      ::close(fd);
      throw InputError(dir, 0, "cannot write the lock file .weft.lock");
    }
    m_fd = fd;
    return;
  }
  throw InputError(dir, 0, "cannot lock the output folder (.weft.lock keeps changing)");
}

OutputDirLock::~OutputDirLock() {
  if (m_fd < 0) return;
  ::unlink(m_path.c_str());  // while still holding the lock (a waiting opener re-checks the inode)
  ::close(m_fd);
}

void refuseToReplaceInput(const std::string& out, const std::vector<std::string>& inputs, const std::string& flag) {
  std::error_code ec;
  for (const auto& in : inputs) {
    if (in.empty()) continue;
    bool same = false;
    if (fs::exists(out, ec) && fs::exists(in, ec)) same = fs::equivalent(out, in, ec) && !ec;
    if (!same) {
      const fs::path a = fs::weakly_canonical(fs::absolute(out, ec), ec), b = fs::weakly_canonical(fs::absolute(in, ec), ec);
      same = !a.empty() && a == b;
    }
    if (same)
      throw InputError(out, 0, (flag.empty() ? std::string() : flag + ": ") + "would replace the input file " + in +
                                   " (choose another output name)");
  }
}

FileRestorer::FileRestorer(const std::string& path) : m_path(path) {
  std::error_code ec;
  m_had = fs::is_regular_file(path, ec);
  if (!m_had) return;
  // ".NAME.tmp-PID-keep": ensureOutputDir removes it once this process is gone (a SIGKILL)
  fs::path p(path);
  m_backup = (p.parent_path() / ("." + p.filename().string() + ".tmp-" + std::to_string(::getpid()) + "-keep")).string();
  fs::remove(m_backup, ec);
  if (::link(path.c_str(), m_backup.c_str()) != 0) {
    fs::copy_file(path, m_backup, fs::copy_options::overwrite_existing, ec);
    if (ec) throw InputError(path, 0, "cannot keep a copy before the run: " + ec.message());
  }
}

void FileRestorer::keep() {
  if (!m_active) return;
  m_active = false;
  if (!m_backup.empty()) discardTemporaryFile(m_backup);
}

FileRestorer::~FileRestorer() {
  if (!m_active) return;
  std::error_code ec;
  if (m_had) fs::rename(m_backup, m_path, ec);
  else fs::remove(m_path, ec);
}

std::string readFileBytes(const std::string& path, size_t maxBytes) {
  requireRegularFile(path);
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open for reading");
  in.seekg(0, std::ios::end);
  std::streamoff size = in.tellg();
  if (size < 0) throw InputError(path, 0, "cannot read");
  if (static_cast<size_t>(size) > maxBytes)
    throw InputError(path, 0, "file too large (" + std::to_string(size) + " bytes)");
  in.seekg(0);
  std::string bytes(static_cast<size_t>(size), '\0');
  if (size > 0 && !in.read(bytes.data(), size)) throw InputError(path, 0, "cannot read");
  return bytes;
}

}  // namespace weft
