// SPDX-License-Identifier: BSD-3-Clause
// `wbwam inspect PATH`: validates a MoT checkpoint, a plain safetensors file or a stats JSON file and
// prints a short summary, or the first problem, named (exit 1). See docs/cli.md.
#ifdef WBWAM_HAS_JSON  // defined by the wbwam::json target

#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

#include "command.hpp"
#include "wbwam/config.hpp"
#include "wbwam/io/file.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/io/stats_json.hpp"
#include "wbwam/model/checkpoint.hpp"

namespace {

std::string shape_text(const std::vector<std::int64_t>& shape) {
  std::string s = "[";
  for (std::size_t i = 0; i < shape.size(); ++i) s += (i ? ", " : "") + std::to_string(shape[i]);
  return s + "]";
}

void print_stats(const wbwam::normalization_stats& s, std::ostream& out, const char* indent) {
  out << indent << "mode: " << wbwam::to_string(s.mode) << "\n"
      << indent << "layout: '" << s.layout << "'\n"
      << indent << "shape: [";
  if (s.step_wise()) out << s.horizon << ", ";
  out << s.dim << "] (" << (s.step_wise() ? "step-wise" : "per-dim") << ")\n"
      << indent << "tables:";
  wbwam::for_each_table(s, [&](const char* name, const wbwam::normalization_stats::table& t, bool) {
    if (t.size() != 0) out << " " << name;
  });
  out << "\n";
}

int inspect_stats(const std::string& path, const std::string& text, std::ostream& out) {
  wbwam::normalization_stats s;
  try {
    s = wbwam::stats_from_json(text);
  } catch (const wbwam::error& e) {
    wbwam::detail::raise("inspect '" + path + "': " + std::string(e.what()).substr(7));
  }
  out << path << ": normalization stats (wbwam.normalization_stats v1), valid\n";
  print_stats(s, out, "  ");
  return 0;
}

int inspect_safetensors(const std::string& path, const std::string& text, std::ostream& out) {
  const wbwam::io::safetensors_file f = [&] {
    try {
      return wbwam::io::safetensors_file::parse(std::vector<unsigned char>(text.begin(), text.end()));
    } catch (const wbwam::error& e) {
      wbwam::detail::raise("inspect '" + path + "': " + std::string(e.what()).substr(7));
    }
  }();
  // Every value must be finite (and the dtype convertible): read each tensor once.
  std::vector<double> scratch;
  std::uint64_t numel = 0;
  for (const auto& t : f.tensors()) {
    scratch.resize(static_cast<std::size_t>(t.numel()));
    try {
      f.copy_values(t, scratch.data());
    } catch (const wbwam::error& e) {
      wbwam::detail::raise("inspect '" + path + "': " + std::string(e.what()).substr(7));
    }
    numel += t.numel();
  }
  const bool checkpoint = f.metadata().count(wbwam::model::checkpoint_keys::format) != 0;
  wbwam::model::checkpoint_info info;
  wbwam::model::mot_config cfg;
  if (checkpoint) {
    try {
      info = wbwam::model::read_checkpoint_info(f);  // format, CRC-32 of every tensor, config, layout, stats
      cfg = wbwam::model::mot_config_from_json(f.metadata(wbwam::model::checkpoint_keys::config));
    } catch (const wbwam::error& e) {
      wbwam::detail::raise("inspect '" + path + "': " + std::string(e.what()).substr(7));
    }
  }
  out << path << ": " << (checkpoint ? "wbwam MoT checkpoint (" + f.metadata(wbwam::model::checkpoint_keys::format) + ")"
                                     : std::string("safetensors file (not a wbwam checkpoint)"))
      << ", valid\n";
  out << "  tensors: " << f.tensors().size() << " (" << numel << " values, all finite)\n";
  for (const auto& t : f.tensors())
    out << "    " << t.name << "  " << wbwam::io::dtype_name(t.type) << " " << shape_text(t.shape) << "\n";
  if (checkpoint) {
    out << "  checksum: CRC-32 of all " << f.tensors().size() << " tensors verified\n";
    out << "  layout: '" << info.layout << "'\n";
    out << "  config: " << wbwam::model::mot_config_to_json(cfg) << "\n";
    if (info.action_stats) {
      out << "  action normalizer:\n";
      print_stats(*info.action_stats, out, "    ");
    } else {
      out << "  action normalizer: none\n";
    }
  } else {
    out << "  checksum: none (only wbwam checkpoints carry one)\n";
    out << "  metadata keys:";
    for (const auto& [k, v] : f.metadata()) out << " " << k;
    out << "\n";
  }
  return 0;
}

int run_inspect(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"path"});
  const std::string& path = args.get("path");
  const std::string text =
      wbwam::io::read_input_file(path, "inspect", wbwam::io::file_limits{wbwam::io::safetensors_limits{}.max_file_bytes});
  // safetensors: an 8-byte little-endian header length N with N + 8 <= size and '{' at byte 8.
  // Anything else is read as a stats JSON file (and named as such when it is not one).
  std::uint64_t n = 0;
  for (std::size_t k = 0; k < 8 && k < text.size(); ++k) n |= std::uint64_t(static_cast<unsigned char>(text[k])) << (8 * k);
  const bool safetensors = text.size() >= 9 && n <= text.size() - 8 && text[8] == '{';
  return safetensors ? inspect_safetensors(path, text, out) : inspect_stats(path, text, out);
}

const wbwam::cli::register_command inspect_command{wbwam::cli::command{
    "inspect",
    "inspect PATH   validate a checkpoint, safetensors or stats JSON file: summary (tensors, dtypes, shapes, "
    "layout, config, checksum) or the first problem",
    &run_inspect}};

}  // namespace

#endif
