// Helpers for tests that edit a copy of a dataset or scenario: a text file
// read whole, rewritten in place, or cut to the rows a predicate keeps.
#pragma once

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include <gtest/gtest.h>

namespace corral::testing {

// The whole of `file` as text; empty when it cannot be read.
inline std::string ReadText(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// Replaces every `from` in `file` by `to`; a test failure when there is none.
inline void Rewrite(const std::filesystem::path& file, const std::string& from,
                    const std::string& to) {
  std::string s = ReadText(file);
  ASSERT_NE(s.find(from), std::string::npos) << file << " has no " << from;
  for (size_t at = s.find(from); at != std::string::npos; at = s.find(from, at + to.size())) {
    s.replace(at, from.size(), to);
  }
  std::ofstream(file, std::ios::trunc | std::ios::binary) << s;
}

// Keeps the rows of the CSV `file` for which keep(line) holds; the header
// row always stays.
inline void KeepRows(const std::filesystem::path& file,
                     const std::function<bool(const std::string&)>& keep) {
  std::istringstream in(ReadText(file));
  std::string kept, line;
  for (bool header = true; std::getline(in, line); header = false) {
    if (header || keep(line)) kept += line + "\n";
  }
  std::ofstream(file, std::ios::trunc | std::ios::binary) << kept;
}

// Adds by_ns to the first column (a stamp [ns]) of every row of the CSV
// `file` but its header.
inline void ShiftStamps(const std::filesystem::path& file, int64_t by_ns) {
  std::istringstream in(ReadText(file));
  std::string rows, line;
  for (bool header = true; std::getline(in, line); header = false) {
    const size_t comma = line.find(',');
    rows += header ? line + "\n"
                   : std::to_string(std::stoll(line.substr(0, comma)) + by_ns) +
                         line.substr(comma) + "\n";
  }
  std::ofstream(file, std::ios::trunc | std::ios::binary) << rows;
}

}  // namespace corral::testing
