// SPDX-License-Identifier: BSD-3-Clause
// Strict JSON for every JSON input of wbwam (stats files, checkpoint metadata, the safetensors header,
// the CLI's fk-loss input). Needs target wbwam::json (nlohmann-json).
//
// - parse_json_strict: a duplicate key in ANY object is an error naming the key and its path
//   (nlohmann would keep the last one silently), so is nesting deeper than `max_depth` (64), and
//   malformed text (nlohmann's message, with the byte position).
// - json_shown: a value for an error message, bounded in length (80 characters) and depth (it
//   never recurses into the value: a 3000-deep array is shown as its type and size), so a message can
//   never overflow the stack or print megabytes.
// - check_keys: every key of an object must be one of a list (a typo is named, never ignored).
#pragma once

#include <cstddef>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/config.hpp"

namespace wbwam::io {

struct json_limits {
  std::size_t max_depth = 64;  ///< deepest accepted nesting of arrays and objects
};

/// `j` for an error message: scalars as JSON text (strings cut at 60 characters), arrays and
/// objects as their type and size, e.g. "an array of 3 entries". Never longer than ~80 characters.
inline std::string json_shown(const nlohmann::json& j) {
  if (j.is_array()) return ::wbwam::detail::concat("an array of ", j.size(), j.size() == 1 ? " entry" : " entries");
  if (j.is_object()) return ::wbwam::detail::concat("an object of ", j.size(), j.size() == 1 ? " key" : " keys");
  if (j.is_string()) {
    const auto& s = j.get_ref<const std::string&>();
    const nlohmann::json cut = s.size() > 60 ? s.substr(0, 60) : s;
    return "the string " + cut.dump(-1, ' ', true, nlohmann::json::error_handler_t::replace) + (s.size() > 60 ? "..." : "");
  }
  if (j.is_boolean()) return j.get<bool>() ? "the boolean true" : "the boolean false";
  if (j.is_null()) return "null";
  if (j.is_discarded()) return "a discarded value";
  return "the number " + j.dump();
}

/// Parses `text` strictly (see the file comment); `what` prefixes every error ("stats file", ...).
inline nlohmann::json parse_json_strict(std::string_view text, std::string_view what, const json_limits& limits = {}) {
  // One frame per open array or object: its keys so far (objects) and the current key.
  struct frame {
    bool object = false;
    std::set<std::string> keys;
    std::string key;
  };
  std::vector<frame> open;
  const auto where = [&] {
    std::string p;
    for (std::size_t i = 0; i + 1 < open.size(); ++i)
      p += open[i].object ? (p.empty() ? "" : ".") + open[i].key : std::string("[]");
    return p.empty() ? std::string("the top-level object") : "'" + p + "'";
  };
  const nlohmann::json::parser_callback_t cb = [&](int depth, nlohmann::json::parse_event_t ev, nlohmann::json& parsed) {
    using e = nlohmann::json::parse_event_t;
    switch (ev) {
      case e::object_start:
      case e::array_start:
        WBWAM_CHECK(static_cast<std::size_t>(depth) < limits.max_depth, what, ": expected JSON nested at most ",
                    limits.max_depth, " levels deep, got deeper");
        open.push_back(frame{ev == e::object_start, {}, {}});
        break;
      case e::key: {
        const auto& k = parsed.get_ref<const std::string&>();
        WBWAM_CHECK(!open.empty() && open.back().keys.insert(k).second, what, ": duplicate key '",
                    k.size() > 60 ? k.substr(0, 60) + "..." : k, "' in ", where(), " (expected every key once)");
        open.back().key = k.size() > 40 ? k.substr(0, 40) + "..." : k;
        break;
      }
      case e::object_end:
      case e::array_end:
        if (!open.empty()) open.pop_back();
        break;
      case e::value:
        break;
    }
    return true;
  };
  try {
    return nlohmann::json::parse(text.begin(), text.end(), cb);
  } catch (const nlohmann::json::exception& ex) {
    ::wbwam::detail::raise(::wbwam::detail::concat(what, ": malformed JSON (expected well-formed JSON): ", ex.what()));
  }
}

/// Throws naming the first key of `obj` that is not in `allowed` (`where` names the object).
inline void check_keys(const nlohmann::json& obj, std::initializer_list<std::string_view> allowed, std::string_view where) {
  for (auto it = obj.begin(); it != obj.end(); ++it) {
    bool ok = false;
    for (std::string_view a : allowed) ok = ok || it.key() == a;
    if (ok) continue;
    std::string list;
    for (std::string_view a : allowed) list += std::string(list.empty() ? "" : ", ") + std::string(a);
    const std::string& k = it.key();
    ::wbwam::detail::raise(::wbwam::detail::concat(where, ": unknown key '", k.size() > 60 ? k.substr(0, 60) + "..." : k,
                                 "' (expected one of: ", list, ")"));
  }
}

}  // namespace wbwam::io
