// SPDX-License-Identifier: BSD-3-Clause
// wbwam kinematics vs KDL on the G1 rev_1_0 (same configurations, same work):
//  - FK of the 13 FK-loss links, and of all 39 frames (KDL: TreeFkSolverPos_recursive per frame);
//  - FK + geometric Jacobians of the 13 links (KDL: ChainJntToJacSolver per link chain);
//  - batched FK of 512 configurations: SIMD lanes vs the scalar path.
// After the run a table prints time per configuration and the ratios.
// Built with -march=native (benchmarks/kinematics/CMakeLists.txt).
// Run: build-dir/benchmarks/kinematics/bench_kinematics --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/tree.hpp>
#include <kdl/treefksolverpos_recursive.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "wbwam/core/random.hpp"
#include "wbwam/kinematics.hpp"
#include "wbwam/robots/g1.hpp"

namespace {

using frames13 = wbwam::robots::g1_fk_loss_frames;
constexpr int n_configs = 512;

struct fixture {
  wbwam::robots::g1<double> model;
  wbwam::robots::g1<double>::data_type data{model};
  std::vector<Eigen::Matrix<double, 29, 1>> qs;
  Eigen::MatrixXd Q;  // 29 × n_configs (one configuration per column)
  KDL::Tree tree;
  std::vector<KDL::JntArray> kdl_tree_qs;             // per configuration, tree joint order
  std::vector<std::string> frame_names, link13_names;
  std::vector<KDL::Chain> chains13;
  std::vector<std::vector<int>> chain13_q;            // per chain: model index of each chain joint
  fixture() : Q(29, n_configs) {
    wbwam::pcg32 g(2026);
    for (int c = 0; c < n_configs; ++c) {
      Eigen::Matrix<double, 29, 1> q;
      for (int j = 0; j < 29; ++j) q(j) = wbwam::uniform(g, model.lower(j), model.upper(j));
      qs.push_back(q);
      Q.col(c) = q;
    }
    const std::string urdf = std::string(WBWAM_DATA_DIR) + "/robots/g1/g1_29dof_rev_1_0.urdf";
    if (!kdl_parser::treeFromFile(urdf, tree)) throw std::runtime_error("KDL could not read " + urdf);
    for (const auto& q : qs) {
      KDL::JntArray qt(tree.getNrOfJoints());
      for (const auto& [name, element] : tree.getSegments()) {
        const KDL::Joint& jt = GetTreeElementSegment(element).getJoint();
        if (jt.getType() == KDL::Joint::None) continue;
        qt(GetTreeElementQNr(element)) = q(model.joint_index(jt.getName()));
      }
      kdl_tree_qs.push_back(qt);
    }
    for (int f = 0; f < model.n_frames(); ++f) frame_names.emplace_back(model.frame_name(f));
    for (int f : frames13::ids) {
      link13_names.emplace_back(model.frame_name(f));
      KDL::Chain chain;
      tree.getChain("pelvis", link13_names.back(), chain);
      std::vector<int> idx;
      for (const auto& s : chain.segments)
        if (s.getJoint().getType() != KDL::Joint::None) idx.push_back(model.joint_index(s.getJoint().getName()));
      chains13.push_back(chain);
      chain13_q.push_back(idx);
    }
  }
};

fixture& fx() {
  static fixture f;
  return f;
}

[[gnu::noinline]] void wbwam_fk13(const wbwam::robots::g1<double>& m, wbwam::robots::g1<double>::data_type& d,
                                  const Eigen::Matrix<double, 29, 1>& q) {
  wbwam::forward_kinematics(m, d, q, frames13{});
}
[[gnu::noinline]] void wbwam_fk_all(const wbwam::robots::g1<double>& m, wbwam::robots::g1<double>::data_type& d,
                                    const Eigen::Matrix<double, 29, 1>& q) {
  wbwam::forward_kinematics(m, d, q);
}

void BM_wbwam_fk13(benchmark::State& state) {
  fixture& f = fx();
  std::size_t c = 0;
  for (auto _ : state) {
    wbwam_fk13(f.model, f.data, f.qs[c++ % n_configs]);
    benchmark::DoNotOptimize(f.data.X_root_frame[2].p.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_wbwam_fk13);

void BM_kdl_fk13(benchmark::State& state) {
  fixture& f = fx();
  KDL::TreeFkSolverPos_recursive solver(f.tree);
  KDL::Frame out;
  std::size_t c = 0;
  for (auto _ : state) {
    const KDL::JntArray& q = f.kdl_tree_qs[c++ % n_configs];
    for (const std::string& name : f.link13_names) {
      solver.JntToCart(q, out, name);
      benchmark::DoNotOptimize(out.p.data);
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_kdl_fk13);

void BM_wbwam_fk_all(benchmark::State& state) {
  fixture& f = fx();
  std::size_t c = 0;
  for (auto _ : state) {
    wbwam_fk_all(f.model, f.data, f.qs[c++ % n_configs]);
    benchmark::DoNotOptimize(f.data.X_root_frame[2].p.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_wbwam_fk_all);

void BM_kdl_fk_all(benchmark::State& state) {
  fixture& f = fx();
  KDL::TreeFkSolverPos_recursive solver(f.tree);
  KDL::Frame out;
  std::size_t c = 0;
  for (auto _ : state) {
    const KDL::JntArray& q = f.kdl_tree_qs[c++ % n_configs];
    for (const std::string& name : f.frame_names) {
      solver.JntToCart(q, out, name);
      benchmark::DoNotOptimize(out.p.data);
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_kdl_fk_all);

[[gnu::noinline]] void wbwam_jac13(const wbwam::robots::g1<double>& m, wbwam::robots::g1<double>::data_type& d,
                                   const Eigen::Matrix<double, 29, 1>& q, Eigen::Matrix<double, 6, 29>* J) {
  wbwam::forward_kinematics(m, d, q, frames13{});
  wbwam::frame_jacobian<"left_shoulder_roll_link">(m, d, J[0]);
  wbwam::frame_jacobian<"left_elbow_link">(m, d, J[1]);
  wbwam::frame_jacobian<"left_wrist_yaw_link">(m, d, J[2]);
  wbwam::frame_jacobian<"right_shoulder_roll_link">(m, d, J[3]);
  wbwam::frame_jacobian<"right_elbow_link">(m, d, J[4]);
  wbwam::frame_jacobian<"right_wrist_yaw_link">(m, d, J[5]);
  wbwam::frame_jacobian<"left_hip_roll_link">(m, d, J[6]);
  wbwam::frame_jacobian<"left_knee_link">(m, d, J[7]);
  wbwam::frame_jacobian<"left_ankle_roll_link">(m, d, J[8]);
  wbwam::frame_jacobian<"right_hip_roll_link">(m, d, J[9]);
  wbwam::frame_jacobian<"right_knee_link">(m, d, J[10]);
  wbwam::frame_jacobian<"right_ankle_roll_link">(m, d, J[11]);
  wbwam::frame_jacobian<"torso_link">(m, d, J[12]);
}

void BM_wbwam_fk_jacobians13(benchmark::State& state) {
  fixture& f = fx();
  std::vector<Eigen::Matrix<double, 6, 29>> J(13);
  std::size_t c = 0;
  for (auto _ : state) {
    wbwam_jac13(f.model, f.data, f.qs[c++ % n_configs], J.data());
    benchmark::DoNotOptimize(J[12].data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_wbwam_fk_jacobians13);

void BM_kdl_jacobians13(benchmark::State& state) {
  fixture& f = fx();
  std::vector<std::unique_ptr<KDL::ChainJntToJacSolver>> solvers;
  std::vector<KDL::JntArray> q(13);
  std::vector<KDL::Jacobian> J;
  for (std::size_t k = 0; k < 13; ++k) {
    solvers.push_back(std::make_unique<KDL::ChainJntToJacSolver>(f.chains13[k]));
    q[k].resize(f.chains13[k].getNrOfJoints());
    J.emplace_back(f.chains13[k].getNrOfJoints());
  }
  std::size_t c = 0;
  for (auto _ : state) {
    const Eigen::Matrix<double, 29, 1>& qc = f.qs[c++ % n_configs];
    for (std::size_t k = 0; k < 13; ++k) {
      for (std::size_t i = 0; i < f.chain13_q[k].size(); ++i) q[k](i) = qc(f.chain13_q[k][i]);
      solvers[k]->JntToJac(q[k], J[k]);
      benchmark::DoNotOptimize(J[k].data.data());
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_kdl_jacobians13);

// 512 configurations of the 13 links, written to the same 156 × B output both ways.
void BM_scalar_fk13_batch512(benchmark::State& state) {
  fixture& f = fx();
  Eigen::MatrixXd out(12 * 13, n_configs);
  for (auto _ : state) {
    for (int b = 0; b < n_configs; ++b) {
      const Eigen::Matrix<double, 29, 1> q = f.Q.col(b);
      wbwam::forward_kinematics(f.model, f.data, q, frames13{});
      for (std::size_t k = 0; k < 13; ++k) {
        const auto& X = f.data.X_root_frame[std::size_t(frames13::ids[k])];
        for (int r = 0; r < 3; ++r) out(12 * int(k) + r, b) = X.p(r);
        for (int cc = 0; cc < 3; ++cc)
          for (int r = 0; r < 3; ++r) out(12 * int(k) + 3 + 3 * cc + r, b) = X.R(r, cc);
      }
    }
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n_configs);
}
BENCHMARK(BM_scalar_fk13_batch512);

template <std::size_t W>
void BM_simd_fk13_batch512(benchmark::State& state) {
  fixture& f = fx();
  wbwam::batch_kinematics<wbwam::robots::g1_spec, W> batch;
  Eigen::MatrixXd out(12 * 13, n_configs);
  for (auto _ : state) {
    batch.forward_kinematics(f.Q, frames13{}, out);
    benchmark::DoNotOptimize(out.data());
    benchmark::ClobberMemory();
  }
  state.SetItemsProcessed(state.iterations() * n_configs);
}
BENCHMARK(BM_simd_fk13_batch512<2>);
BENCHMARK(BM_simd_fk13_batch512<4>);
BENCHMARK(BM_simd_fk13_batch512<8>);

// Records CPU ns per configuration (from items_per_second) for the ratio table; with
// --benchmark_repetitions the median aggregate is used.
class ratio_reporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs) {
      std::string name = r.benchmark_name();
      const bool aggregate = r.run_type == Run::RT_Aggregate;
      if (aggregate && r.aggregate_name != "median") continue;
      if (aggregate) name = name.substr(0, name.size() - std::string("_median").size());
      const auto it = r.counters.find("items_per_second");
      if (it != r.counters.end() && double(it->second) > 0) ns[name] = 1e9 / double(it->second);
    }
    ConsoleReporter::ReportRuns(runs);
  }
  std::map<std::string, double> ns;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  ratio_reporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  if (reporter.ns.empty()) {  // --benchmark_list_tests, or a filter that matched nothing
    benchmark::Shutdown();
    return 0;
  }
  auto get = [&](const char* n) { return reporter.ns.count(n) ? reporter.ns[n] : 0.0; };
  const double fk13 = get("BM_wbwam_fk13"), kdl13 = get("BM_kdl_fk13");
  const double fkall = get("BM_wbwam_fk_all"), kdlall = get("BM_kdl_fk_all");
  const double jac = get("BM_wbwam_fk_jacobians13"), kdljac = get("BM_kdl_jacobians13");
  const double scalar = get("BM_scalar_fk13_batch512"), simd4 = get("BM_simd_fk13_batch512<4>");
  const double simd2 = get("BM_simd_fk13_batch512<2>"), simd8 = get("BM_simd_fk13_batch512<8>");
  std::printf("\n%-44s %12s %12s %10s\n", "per configuration", "wbwam [ns]", "other [ns]", "ratio");
  std::printf("%-44s %12.1f %12.1f %9.1fx  (KDL TreeFkSolverPos_recursive; target wbwam < 300 ns: %s)\n", "FK of the 13 FK-loss links", fk13, kdl13,
              kdl13 / fk13, fk13 > 0 && fk13 < 300 ? "met" : "NOT met");
  std::printf("%-44s %12.1f %12.1f %9.1fx  (KDL TreeFkSolverPos_recursive per frame)\n", "FK of all 39 frames", fkall, kdlall, kdlall / fkall);
  std::printf("%-44s %12.1f %12.1f %9.1fx  (KDL ChainJntToJacSolver per link)\n", "FK + Jacobians of the 13 links", jac, kdljac, kdljac / jac);
  const double best = std::min({simd2, simd4, simd8});
  std::printf("%-44s %12.1f %12.1f %9.1fx  (scalar path; target >= 4x with the best width: %s)\n",
              "batched FK13, 512 configs, simd<2>", simd2, scalar, scalar / simd2, best > 0 && scalar / best >= 4 ? "met" : "NOT met");
  std::printf("%-44s %12.1f %12.1f %9.1fx\n", "batched FK13, 512 configs, simd<4>", simd4, scalar, scalar / simd4);
  std::printf("%-44s %12.1f %12.1f %9.1fx\n", "batched FK13, 512 configs, simd<8>", simd8, scalar, scalar / simd8);
  std::printf("(native vector width of this build: %zu doubles; simd<W> beyond it is W/%zu vectors)\n", wbwam::detail::native_lanes,
              wbwam::detail::native_lanes);
  benchmark::Shutdown();
  return 0;
}
