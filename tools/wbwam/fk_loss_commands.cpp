// SPDX-License-Identifier: BSD-3-Clause
// `wbwam fk-loss --input FILE.json [--urdf PATH] [--no-gradient]`: the WB-WAM FK loss, its metrics
// and dloss/dv̂ for a batch stored in JSON (schema: docs/fk_loss.md; parsed by fk_loss_input.hpp).
#ifdef WBWAM_HAS_JSON  // defined by the wbwam::json target

#include <iomanip>
#include <string>

#include "command.hpp"
#include "fk_loss_input.hpp"
#include "wbwam/config.hpp"
#include "wbwam/io/file.hpp"
#include "wbwam/io/json.hpp"
#include "wbwam/robots/g1_29dof_rev_1_0.hpp"
#ifdef WBWAM_HAS_URDF  // defined by the wbwam::urdf target
#include "wbwam/io/urdf.hpp"
#define WBWAM_FK_LOSS_CLI_URDF 1
#endif

namespace {

int run(const wbwam::cli::arguments& args, std::ostream& out) {
  args.allow_only({"input", "urdf", "no-gradient"});
  const std::string path = args.get("input");
  const std::string what = "fk-loss --input '" + path + "'";
  const std::string text = wbwam::io::read_input_file(path, "fk-loss --input JSON file");
  const wbwam::cli::fk_loss_input in = wbwam::cli::parse_fk_loss_input(wbwam::io::parse_json_strict(text, what));
  const bool gradient = !args.has("no-gradient");
  nlohmann::json result;
  if (args.has("urdf")) {
#ifdef WBWAM_FK_LOSS_CLI_URDF
    const auto model = wbwam::build_model<double>(wbwam::load_urdf_file(args.get("urdf")));
    result = wbwam::cli::evaluate_fk_loss(model, in, gradient);
#else
    wbwam::detail::raise("fk-loss --urdf: this wbwam was built without urdfdom");
#endif
  } else {
    result = wbwam::cli::evaluate_fk_loss(wbwam::robots::g1_29dof_rev_1_0<double>(), in, gradient);
  }
  out << std::setprecision(17) << result.dump(2) << "\n";
  return 0;
}

const wbwam::cli::register_command fk_loss_command{wbwam::cli::command{
    "fk-loss",
    "fk-loss --input FILE.json [--urdf PATH] [--no-gradient]: WB-WAM FK loss, metrics and dloss/dv_hat (docs/fk_loss.md)",
    &run}};

}  // namespace

#endif
