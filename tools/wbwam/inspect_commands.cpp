// SPDX-License-Identifier: BSD-3-Clause
// `wbwam inspect PATH`: validates a MoT checkpoint, a plain safetensors file, a stats JSON file, an
// episode store (a folder with index.json) or a stage configuration (.yaml / .yml) and prints a short
// summary, or the first problem, named (exit 1). See docs/cli.md.
#ifdef WBWAM_HAS_JSON  // defined by the wbwam::json target

#include <cstddef>
#include <ostream>
#include <string>
#include <vector>

#include "command.hpp"
#include <filesystem>
#include <map>

#include "wbwam/config.hpp"
#include "wbwam/data/episode_store.hpp"
#include "wbwam/io/file.hpp"
#include "wbwam/io/safetensors.hpp"
#include "wbwam/io/stats_json.hpp"
#include "wbwam/model/checkpoint.hpp"
#ifdef WBWAM_HAS_YAML
#include "wbwam/train/config.hpp"
#endif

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

[[noreturn]] void rethrow_named(const std::string& path, const wbwam::error& e) {
  wbwam::detail::raise("inspect '" + path + "': " + std::string(e.what()).substr(7));
}

// An episode store: the index, then every shard's size, CRC-32 and header, then every episode's
// fields (data::validate), one episode in memory at a time.
int inspect_episode_store(const std::string& path, std::ostream& out) {
  std::map<std::string, std::size_t> per_source;
  std::size_t frames = 0, with_video = 0;
  std::size_t shards = 0, episodes = 0;
  try {
    wbwam::data::episode_store_reader r(path);
    r.verify_all();
    r.for_each([&](const wbwam::data::episode& e) {
      ++per_source[e.source];
      frames += static_cast<std::size_t>(e.frames());
      with_video += e.video.empty() ? 0 : 1;
    });
    shards = r.shards().size();
    episodes = r.size();
  } catch (const wbwam::error& e) {
    rethrow_named(path, e);
  }
  out << path << ": episode store, valid\n"
      << "  episodes: " << episodes << " (" << frames << " rows, " << with_video << " with video)\n"
      << "  shards: " << shards << " (size and CRC-32 of each verified, every episode validated)\n"
      << "  sources:";
  for (const auto& [source, n] : per_source) out << " " << source << " (" << n << ")";
  out << "\n";
  return 0;
}

int inspect_stage_config(const std::string& path, std::ostream& out) {
#ifdef WBWAM_HAS_YAML
  wbwam::train::stage_config c;
  try {
    c = wbwam::train::load_stage_config(path);
  } catch (const wbwam::error& e) {
    rethrow_named(path, e);
  }
  out << path << ": stage configuration, valid\n" << wbwam::train::to_yaml(c);
  return 0;
#else
  wbwam::detail::raise("inspect '" + path + "': this wbwam was built without yaml-cpp (stage configurations)");
#endif
}

int run_inspect(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"path"});
  const std::string& path = args.get("path");
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) {
    if (std::filesystem::exists(std::filesystem::path(path) / "index.json", ec)) return inspect_episode_store(path, out);
    wbwam::detail::raise("inspect '" + path +
                         "': expected a regular file, got a directory (and no index.json in it: not an episode "
                         "store either)");
  }
  const std::string ext = std::filesystem::path(path).extension().string();
  if (ext == ".yaml" || ext == ".yml") return inspect_stage_config(path, out);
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
    "inspect PATH   validate a checkpoint, safetensors or stats JSON file, an episode store folder or a stage "
    "configuration (.yaml): summary (tensors, dtypes, shapes, layout, config, checksums) or the first problem",
    &run_inspect}};

}  // namespace

#endif
