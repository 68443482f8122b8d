// Atomic file writes and guarded reads (see weft/file_util.hpp).
#include "weft/file_util.hpp"

#include <signal.h>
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

std::string readFileBytes(const std::string& path, size_t maxBytes) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, 0, "no such file");
  if (fs::is_directory(path, ec)) throw InputError(path, 0, "is a directory, expected a file");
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
