// SPDX-License-Identifier: BSD-3-Clause
#include <algorithm>
#include <charconv>
#include <cmath>
#include <iostream>
#include <sstream>

#include "command.hpp"
#include "wbwam/config.hpp"

namespace wbwam::cli {

std::vector<command>& registry() {
  static std::vector<command> commands;
  return commands;
}

arguments::arguments(const std::vector<std::string>& argv) {
  for (std::size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    WBWAM_CHECK(a.rfind("--", 0) == 0 && a.size() > 2, "expected an option of the form --name, got '", a, "'");
    const std::string key = a.substr(2);
    WBWAM_CHECK(values_.count(key) == 0, "option --", key, " given twice");
    if (i + 1 < argv.size() && argv[i + 1].rfind("--", 0) != 0) {
      values_[key] = argv[++i];
    } else {
      values_[key] = "";
    }
  }
}

const std::string& arguments::get(const std::string& key) const {
  auto it = values_.find(key);
  WBWAM_CHECK(it != values_.end(), "missing required option --", key);
  return it->second;
}

std::string arguments::get_or(const std::string& key, const std::string& fallback) const {
  auto it = values_.find(key);
  return it == values_.end() ? fallback : it->second;
}

double parse_double(const std::string& text, const std::string& what) {
  double v = 0;
  const char* begin = text.data();
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(begin, end, v);
  const std::string shown = text.size() > 80 ? text.substr(0, 80) + "..." : text;
  WBWAM_CHECK(ec == std::errc() && ptr == end && !text.empty(), what, ": expected a number, got '", shown, "'");
  WBWAM_CHECK(std::isfinite(v), what, ": expected a finite number, got '", shown, "'");
  return v;
}

namespace {
std::string concat_item(const std::string& key, std::size_t index) {
  return "--" + key + " item " + std::to_string(index + 1);
}
}  // namespace

double arguments::get_double(const std::string& key, double fallback) const {
  return has(key) ? parse_double(get(key), "--" + key) : fallback;
}

long arguments::get_long(const std::string& key, long fallback) const {
  if (!has(key)) return fallback;
  const std::string& text = get(key);
  long v = 0;
  auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  WBWAM_CHECK(ec == std::errc() && ptr == text.data() + text.size() && !text.empty(), "--", key,
              ": expected an integer, got '", text, "'");
  return v;
}

std::vector<double> arguments::get_doubles(const std::string& key) const {
  // Split on every comma, so an empty item (",1", "1,,2", a trailing "1,") is an error, not dropped.
  const std::string& text = get(key);
  WBWAM_CHECK(!text.empty(), "--", key, ": expected a comma-separated list of numbers, got nothing");
  std::vector<double> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t comma = text.find(',', start);
    const std::string item = text.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
    WBWAM_CHECK(!item.empty(), "--", key, ": expected a number at item ", out.size() + 1,
                " of the comma-separated list, got an empty item in '", text.substr(0, 80),
                text.size() > 80 ? "...'" : "'", comma == std::string::npos ? " (a trailing comma?)" : "");
    out.push_back(parse_double(item, concat_item(key, out.size())));
    if (comma == std::string::npos) break;
    start = comma + 1;
  }
  return out;
}

void arguments::allow_only(const std::vector<std::string>& known) const {
  for (const auto& [key, value] : values_) {
    if (std::find(known.begin(), known.end(), key) == known.end()) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "--" : ", --") + k;
      detail::raise(detail::concat("unknown option --", key, "; expected one of: ", list));
    }
  }
}

}  // namespace wbwam::cli

int main(int argc, char** argv) {
  using namespace wbwam::cli;
  auto& commands = registry();
  std::sort(commands.begin(), commands.end(), [](const command& a, const command& b) { return a.name < b.name; });
  const std::string name = argc > 1 ? argv[1] : "help";
  if (name == "help" || name == "--help" || name == "-h") {
    std::cout << "usage: wbwam <command> [--option value ...]\ncommands:\n";
    for (const auto& c : commands) std::cout << "  " << c.usage << "\n";
    return argc > 1 ? 0 : 2;
  }
  for (const auto& c : commands) {
    if (c.name != name) continue;
    try {
      std::vector<std::string> rest(argv + 2, argv + argc);
      if (name == "inspect" && !rest.empty() && rest[0].rfind("--", 0) != 0) rest.insert(rest.begin(), "--path");
      arguments args(rest);
      return c.run(args, std::cout);
    } catch (const std::exception& e) {
      std::cerr << e.what() << "\n";
      return 1;
    } catch (...) {
      std::cerr << "wbwam " << name << ": unexpected error (not a std::exception)\n";
      return 1;
    }
  }
  std::cerr << "wbwam: unknown command '" << name << "'; run 'wbwam help' for the list\n";
  return 2;
}
