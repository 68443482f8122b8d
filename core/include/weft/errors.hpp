// User-facing error types. An InputError is a problem with something the user gave us (a file,
// a flag); the app boundary prints its message as one line and exits with code 2.
// Programmer errors are assertions / std::logic_error and exit with code 1.
#pragma once
#include <stdexcept>
#include <string>

namespace weft {

class InputError : public std::runtime_error {
 public:
  // "FILE:LINE: what is wrong" (line 0 = the file as a whole).
  InputError(const std::string& file, long line, const std::string& what)
      : std::runtime_error(format(file, line, what)), m_file(file), m_line(line) {}
  explicit InputError(const std::string& what) : std::runtime_error(what), m_line(0) {}
  const std::string& file() const { return m_file; }
  long line() const { return m_line; }

 private:
  static std::string format(const std::string& file, long line, const std::string& what) {
    if (file.empty()) return what;
    if (line > 0) return file + ":" + std::to_string(line) + ": " + what;
    return file + ": " + what;
  }
  std::string m_file;
  long m_line;
};

}  // namespace weft
