// SPDX-License-Identifier: BSD-3-Clause
// A strict, non-recursive pre-scan of URDF text, run before urdfdom ever sees it. It bounds the
// file size and the element nesting depth (TinyXML 1, which urdfdom uses, recurses once per
// nesting level and overflows the stack on very deep input), and it records the names of the
// <link> and <joint> elements directly under <robot> in DOCUMENT order (urdfdom keeps them in
// alphabetical std::maps). The scanner accepts a strict subset of what TinyXML accepts: anything
// it does not understand is an error, so it can never see fewer elements than TinyXML would.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

#include "wbwam/config.hpp"

namespace wbwam {

/// Resource limits applied to untrusted URDF text before it is parsed.
struct urdf_limits {
  std::size_t max_bytes = std::size_t(32) << 20;  ///< largest accepted file / string [bytes]
  std::size_t max_depth = 100;                    ///< deepest accepted element nesting (tinyxml2's cap)
};

namespace detail {

/// What the pre-scan learned: element names under <robot>, in document order.
struct urdf_scan_result {
  std::string robot_name;
  std::vector<std::string> link_names;
  std::vector<std::string> joint_names;
  std::size_t max_depth = 0;
};

class urdf_scanner {
 public:
  urdf_scanner(std::string_view xml, const urdf_limits& limits) : s_(xml), limits_(limits) {}

  urdf_scan_result run() {
    WBWAM_CHECK(s_.size() <= limits_.max_bytes, "URDF: expected at most ", limits_.max_bytes,
                " bytes, got ", s_.size());
    WBWAM_CHECK(!s_.empty(), "URDF: expected an XML document, got an empty string");
    for (std::size_t k = 0; k < s_.size(); ++k)
      if (s_[k] == '\0') fail("a NUL byte, which XML does not allow");
    if (s_.substr(0, 3) == "\xEF\xBB\xBF") i_ = 3;  // UTF-8 byte order mark
    bool root_seen = false;
    while (i_ < s_.size()) {
      const std::size_t lt = s_.find('<', i_);
      check_text(i_, lt == std::string_view::npos ? s_.size() : lt);
      if (lt == std::string_view::npos) break;
      i_ = lt;
      if (starts("<!--")) {
        skip_past("-->", i_ + 4, "an unterminated comment");
      } else if (starts("<![CDATA[")) {
        if (stack_.empty()) fail("CDATA outside of any element");
        skip_past("]]>", i_ + 9, "an unterminated CDATA section");
      } else if (starts("<!")) {
        if (!stack_.empty() || root_seen) fail("a <!...> declaration inside or after the root element");
        skip_declaration(i_ + 2, '!');
      } else if (starts("<?")) {
        if (!stack_.empty() || root_seen) fail("a <?...?> instruction inside or after the root element");
        skip_declaration(i_ + 2, '?');
      } else if (starts("</")) {
        close_tag();
      } else {
        if (stack_.empty() && root_seen) fail("a second top-level element (a URDF has one <robot>)");
        open_tag();
        root_seen = true;
      }
    }
    if (!stack_.empty()) fail("end of input inside <" + stack_.back() + "> (unclosed element)");
    if (!root_seen) fail("no root element");
    return std::move(result_);
  }

 private:
  [[noreturn]] void fail(const std::string& what) const {
    raise(concat("URDF: malformed XML at byte ", i_, ": expected well-formed XML, got ", what));
  }

  bool starts(std::string_view p) const { return s_.substr(i_, p.size()) == p; }
  static bool is_space(char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; }
  static bool is_name_start(char c) {
    return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || c == '_';
  }
  static bool is_name_char(char c) {
    return is_name_start(c) || (c >= '0' && c <= '9') || c == '-' || c == '.' || c == ':';
  }

  void check_text(std::size_t from, std::size_t to) const {
    if (!stack_.empty()) return;  // character data inside elements is ignored
    for (std::size_t k = from; k < to; ++k)
      if (!is_space(s_[k])) {
        raise(concat("URDF: malformed XML at byte ", k,
                     ": expected only whitespace outside the root element, got '", s_[k], "'"));
      }
  }

  void skip_past(std::string_view terminator, std::size_t from, const char* what) {
    const std::size_t e = s_.find(terminator, from);
    if (e == std::string_view::npos) fail(what);
    i_ = e + terminator.size();
  }

  // <?xml ...?> and <!DOCTYPE ...>: TinyXML ends both at the first '>', so we do too, and we
  // refuse any '<' before it (an internal DTD subset) rather than guess.
  void skip_declaration(std::size_t from, char kind) {
    const std::size_t gt = s_.find('>', from);
    if (gt == std::string_view::npos) fail("an unterminated <! or <? declaration");
    const std::string_view body = s_.substr(from, gt - from);
    if (body.find('<') != std::string_view::npos || body.find('[') != std::string_view::npos)
      fail("a declaration with an internal subset (not supported)");
    if (kind == '?' && (body.empty() || body.back() != '?')) fail("a <? instruction not closed by ?>");
    i_ = gt + 1;
  }

  std::string_view read_name() {
    const std::size_t b = i_;
    if (i_ >= s_.size() || !is_name_start(s_[i_])) fail("a tag or attribute without a valid name");
    while (i_ < s_.size() && is_name_char(s_[i_])) ++i_;
    return s_.substr(b, i_ - b);
  }
  void skip_space() {
    while (i_ < s_.size() && is_space(s_[i_])) ++i_;
  }

  // Decodes the five predefined XML entities; any other '&' is refused.
  std::string decode(std::string_view v) const {
    std::string out;
    out.reserve(v.size());
    for (std::size_t k = 0; k < v.size(); ++k) {
      if (v[k] != '&') {
        out.push_back(v[k]);
        continue;
      }
      static constexpr std::string_view names[] = {"&amp;", "&lt;", "&gt;", "&quot;", "&apos;"};
      static constexpr char chars[] = {'&', '<', '>', '"', '\''};
      bool done = false;
      for (int e = 0; e < 5 && !done; ++e)
        if (v.substr(k, names[e].size()) == names[e]) {
          out.push_back(chars[e]);
          k += names[e].size() - 1;
          done = true;
        }
      if (!done) fail("an entity other than &amp; &lt; &gt; &quot; &apos; in a name attribute");
    }
    return out;
  }

  void open_tag() {
    ++i_;  // '<'
    const std::string_view tag = read_name();
    const bool record = stack_.size() == 1 && (tag == "link" || tag == "joint");
    const bool is_root = stack_.empty();
    if (is_root && tag != "robot") fail("root element <" + std::string(tag) + "> (a URDF's root is <robot>)");
    std::vector<std::string_view> seen;
    bool has_name = false;
    std::string name;
    for (;;) {
      const std::size_t before = i_;
      skip_space();
      if (i_ >= s_.size()) fail("end of input inside a tag");
      if (s_[i_] == '>' || starts("/>")) break;
      if (i_ == before) fail("no whitespace between attributes");
      const std::string_view attribute = read_name();
      // URDF tags carry a handful of attributes; the cap keeps the duplicate check linear.
      if (seen.size() >= max_attributes) fail("more than 64 attributes in one tag");
      for (std::string_view a : seen)
        if (a == attribute) fail("the attribute '" + std::string(attribute) + "' twice in one tag");
      seen.push_back(attribute);
      skip_space();
      if (i_ >= s_.size() || s_[i_] != '=') fail("an attribute without '=' (unquoted or valueless)");
      ++i_;
      skip_space();
      if (i_ >= s_.size() || (s_[i_] != '"' && s_[i_] != '\'')) fail("an unquoted attribute value");
      const char quote = s_[i_++];
      const std::size_t e = s_.find(quote, i_);
      if (e == std::string_view::npos) fail("an unterminated attribute value");
      const std::string_view value = s_.substr(i_, e - i_);
      if (value.find('<') != std::string_view::npos) fail("'<' inside an attribute value");
      if ((record || is_root) && attribute == "name") {
        has_name = true;
        name = decode(value);
      }
      i_ = e + 1;
    }
    const bool self_closing = s_[i_] == '/';
    i_ += self_closing ? 2 : 1;
    if (is_root) result_.robot_name = has_name ? name : std::string();
    if (record) {
      if (!has_name) raise(concat("URDF: a <", tag, "> element without a name attribute (byte ", i_, ")"));
      (tag == "link" ? result_.link_names : result_.joint_names).push_back(std::move(name));
    }
    if (!self_closing) {
      stack_.emplace_back(tag);
      if (stack_.size() > result_.max_depth) result_.max_depth = stack_.size();
      WBWAM_CHECK(stack_.size() <= limits_.max_depth, "URDF: expected XML nesting depth at most ",
                  limits_.max_depth, ", got deeper at byte ", i_);
    } else if (result_.max_depth < stack_.size() + 1) {
      result_.max_depth = stack_.size() + 1;
    }
  }

  void close_tag() {
    i_ += 2;  // "</"
    const std::string_view tag = read_name();
    skip_space();
    if (i_ >= s_.size() || s_[i_] != '>') fail("a closing tag without '>'");
    ++i_;
    if (stack_.empty()) fail("</" + std::string(tag) + "> with no open element");
    if (stack_.back() != tag) fail("</" + std::string(tag) + "> closing <" + stack_.back() + ">");
    stack_.pop_back();
  }

  static constexpr std::size_t max_attributes = 64;
  std::string_view s_;
  urdf_limits limits_;
  std::size_t i_ = 0;
  std::vector<std::string> stack_;
  urdf_scan_result result_;
};

/// Pre-scans URDF text: size and depth limits, strict well-formedness, document order of names.
inline urdf_scan_result scan_urdf_xml(std::string_view xml, const urdf_limits& limits) {
  return urdf_scanner(xml, limits).run();
}

}  // namespace detail
}  // namespace wbwam
