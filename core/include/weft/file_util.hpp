// File helpers shared by every writer: atomic writes (temporary file in the same folder, then
// rename) so that a crash, a kill or a full disk never leaves a half-written output behind.
#pragma once
#include <string>
#include <utility>
#include <vector>

namespace weft {

// Writes `bytes` to `path` atomically. Throws InputError naming the path if the folder is missing
// or unwritable or the disk is full (the temporary file is removed).
void writeFileAtomically(const std::string& path, const std::string& bytes);

// For writers that need a file name (cairo, PNG): returns a temporary path next to `path`;
// write there, then call commitTemporaryFile(tmp, path) (rename) or discardTemporaryFile(tmp).
std::string temporaryPathFor(const std::string& path);
void commitTemporaryFile(const std::string& tmp, const std::string& path);
void discardTemporaryFile(const std::string& tmp);

// Several files written as one set (all or nothing): add() writes each file to a temporary next
// to it (the checks and errors of writeFileAtomically), commit() renames them all into place once
// every add() succeeded. A set destroyed without commit() (an exception, a full disk) removes its
// temporaries and leaves every previous file as it was. The renames are in one folder, so after
// the last write the only failure left is a rename, e.g. onto a directory, which add() refuses.
class FileSetWriter {
 public:
  FileSetWriter() = default;
  FileSetWriter(const FileSetWriter&) = delete;
  FileSetWriter& operator=(const FileSetWriter&) = delete;
  ~FileSetWriter();
  void add(const std::string& path, const std::string& bytes);
  void commit();

 private:
  std::vector<std::pair<std::string, std::string>> m_staged;  // temporary -> final path
};

// An output folder reserved for one run: DIR/.weft.lock holds the PID of the run and an
// exclusive flock (released by the kernel when the process dies, so a lock left by a killed run
// is taken over). A second run on the same folder throws InputError naming the holder's PID.
// The lock file is removed when the lock is destroyed.
class OutputDirLock {
 public:
  explicit OutputDirLock(const std::string& dir);
  OutputDirLock(const OutputDirLock&) = delete;
  OutputDirLock& operator=(const OutputDirLock&) = delete;
  ~OutputDirLock();

 private:
  std::string m_path;
  int m_fd = -1;
};

// Throws InputError "OUT: would replace the input FILE" when the output path `out` names the same
// file as one of `inputs` (the same path, or a link to the same file); empty entries are skipped.
void refuseToReplaceInput(const std::string& out, const std::vector<std::string>& inputs,
                          const std::string& flag = "");

// Keeps a file as it was unless the run that may replace it succeeds: the constructor makes a
// hard link (or copy) of `path` if it exists; keep() drops it (the run succeeded), otherwise the
// destructor puts the old file back (or removes the new one when there was none).
class FileRestorer {
 public:
  explicit FileRestorer(const std::string& path);
  FileRestorer(const FileRestorer&) = delete;
  FileRestorer& operator=(const FileRestorer&) = delete;
  ~FileRestorer();
  void keep();  // the new state is the one to keep

 private:
  std::string m_path, m_backup;
  bool m_had = false, m_active = true;
};

// Creates a folder (and parents) for outputs; throws InputError if it cannot be created or is a file.
void ensureOutputDir(const std::string& dir);

// A name or message as one printable line: control characters (newline, ESC of ANSI escape
// sequences, ...) and DEL become \n, \r, \t or \xNN; everything else (UTF-8 included) is kept.
std::string printable(const std::string& text);

// Throws InputError unless `path` is an existing regular file (or a link to one): a FIFO, a
// device or a socket is refused before anything opens it (opening a FIFO blocks).
void requireRegularFile(const std::string& path);

// Reads a whole file; throws InputError (missing, directory, FIFO/device/socket, unreadable,
// larger than maxBytes).
std::string readFileBytes(const std::string& path, size_t maxBytes = size_t(1) << 31);

}  // namespace weft
