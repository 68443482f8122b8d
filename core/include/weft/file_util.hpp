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

// Creates a folder (and parents) for outputs; throws InputError if it cannot be created or is a file.
void ensureOutputDir(const std::string& dir);

// Reads a whole file; throws InputError (missing, directory, unreadable, larger than maxBytes).
std::string readFileBytes(const std::string& path, size_t maxBytes = size_t(1) << 31);

}  // namespace weft
