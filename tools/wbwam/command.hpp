// SPDX-License-Identifier: BSD-3-Clause
// The `wbwam` command-line tool: each subcommand lives in its own *_commands.cpp and registers
// itself with a static `register_command` object; main.cpp only dispatches.
#pragma once

#include <map>
#include <ostream>
#include <string>
#include <vector>

namespace wbwam::cli {

/// Parsed `--key value` / `--flag` arguments of one subcommand.
class arguments {
 public:
  explicit arguments(const std::vector<std::string>& argv);
  bool has(const std::string& key) const { return values_.count(key) != 0; }
  /// The value of `--key`; throws wbwam::error naming the key when it is missing.
  const std::string& get(const std::string& key) const;
  std::string get_or(const std::string& key, const std::string& fallback) const;
  double get_double(const std::string& key, double fallback) const;
  long get_long(const std::string& key, long fallback) const;
  /// Comma-separated list of doubles, e.g. `--sigma 0.1,0.5`.
  std::vector<double> get_doubles(const std::string& key) const;
  /// Throws wbwam::error listing any `--key` not in `known`.
  void allow_only(const std::vector<std::string>& known) const;

 private:
  std::map<std::string, std::string> values_;
};

/// Parses a finite double with std::from_chars (locale-independent); throws wbwam::error naming `what`.
double parse_double(const std::string& text, const std::string& what);

struct command {
  std::string name;
  std::string usage;  ///< one line, shown by `wbwam help`
  int (*run)(const arguments& args, std::ostream& out);
};

std::vector<command>& registry();

struct register_command {
  explicit register_command(command c) { registry().push_back(std::move(c)); }
};

}  // namespace wbwam::cli
