// SPDX-License-Identifier: BSD-3-Clause
// Runs the built `wbwam` (path in argv[1]) and checks the numbers in its JSON against the library.
// Exit 0 when every check passes; prints each failure otherwise.
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <iostream>
#include <string>
#include <vector>

#include "wbwam/flow/loss_weight.hpp"
#include "wbwam/flow/schedule.hpp"
#include "wbwam/flow/time_sampler.hpp"

namespace {

int failures = 0;

void check(bool ok, const std::string& what) {
  if (!ok) {
    ++failures;
    std::cerr << "FAIL: " << what << "\n";
  }
}

struct run_result {
  int status;
  std::string out;
};

run_result run(const std::string& exe, const std::string& args) {
  const std::string cmd = "\"" + exe + "\" " + args + " 2>&1";
  FILE* pipe = popen(cmd.c_str(), "r");
  if (!pipe) {
    std::cerr << "cannot run " << cmd << "\n";
    std::exit(2);
  }
  std::string out;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), pipe)) > 0) out.append(buf.data(), n);
  const int status = pclose(pipe);
  return {status, out};
}

/// The numbers of the JSON array under "key" (our writer's flat format: "key": [a, b, ...]).
std::vector<double> array_of(const std::string& json, const std::string& key) {
  std::vector<double> v;
  const std::size_t at = json.find("\"" + key + "\": [");
  if (at == std::string::npos) return v;
  std::size_t i = json.find('[', at) + 1;
  const std::size_t end = json.find(']', i);
  while (i < end) {
    char* stop = nullptr;
    v.push_back(std::strtod(json.c_str() + i, &stop));
    i = std::size_t(stop - json.c_str());
    while (i < end && (json[i] == ',' || json[i] == ' ')) ++i;
  }
  return v;
}

/// The number under "key" ("key": 1.5).
double number_of(const std::string& json, const std::string& key) {
  const std::size_t at = json.find("\"" + key + "\": ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + key.size() + 4, nullptr);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 2) {
    std::cerr << "usage: flow_cli_check <path to wbwam>\n";
    return 2;
  }
  const std::string exe = argv[1];

  {  // schedule: exactly the library's sigmas, timesteps = 1000 sigma for k < N
    const run_result r = run(exe, "schedule --steps 20 --shift 5");
    check(r.status == 0, "schedule exits 0: " + r.out);
    const std::vector<double> sig = array_of(r.out, "sigmas"), ts = array_of(r.out, "timesteps");
    const wbwam::shifted_schedule s(20, 5.0);
    check(sig.size() == 21 && ts.size() == 20, "schedule: 21 sigmas and 20 timesteps");
    for (std::size_t k = 0; k < sig.size() && k <= 20; ++k)
      check(sig[k] == s.sigma(k), "schedule sigma " + std::to_string(k));
    for (std::size_t k = 0; k < ts.size() && k < 20; ++k)
      check(ts[k] == s.timestep(k), "schedule timestep " + std::to_string(k));
    const run_result lin = run(exe, "schedule --steps 4 --grid linear");
    check(array_of(lin.out, "sigmas") == std::vector<double>{1, 0.75, 0.5, 0.25, 0}, "linear schedule: " + lin.out);
    const run_result ov = run(exe, "schedule --steps 10 --shift 5 --sigma-shift 3");
    check(
        number_of(ov.out, "shift") == 3.0 && array_of(ov.out, "sigmas")[5] == wbwam::shifted_schedule(10, 3.0).sigma(5),
        "sigma-shift override: " + ov.out);
  }
  {  // weight
    const run_result r = run(exe, "weight --sigma 0.1,0.5,0.9");
    check(r.status == 0, "weight exits 0: " + r.out);
    const wbwam::gaussian_bump_weight w;
    const std::vector<double> got = array_of(r.out, "w");
    check(got.size() == 3, "weight: three values");
    const double sig[3] = {0.1, 0.5, 0.9};
    for (std::size_t i = 0; i < got.size() && i < 3; ++i)
      check(got[i] == w(wbwam::sigma_time(sig[i])), "weight value " + std::to_string(i));
    check(number_of(r.out, "y_min") == w.y_min() && number_of(r.out, "normalizer") == w.normalizer(),
          "weight constants");
    check(array_of(run(exe, "weight --weight uniform --sigma 0.3").out, "w") == std::vector<double>{1.0}, "uniform");
  }
  {  // sample-times: the same draws as the library with the same seed
    const run_result r = run(exe, "sample-times --sampler shifted --shift 5 --n 200 --seed 3");
    check(r.status == 0, "sample-times exits 0: " + r.out);
    const std::vector<double> got = array_of(r.out, "times");
    wbwam::pcg32 g(3);
    std::vector<wbwam::sigma_time> ref(200);
    wbwam::shifted_uniform_sampler(5.0).fill(g, std::span<wbwam::sigma_time>(ref));
    check(got.size() == 200, "sample-times: 200 times");
    for (std::size_t i = 0; i < got.size() && i < 200; ++i)
      check(got[i] == ref[i].value(), "sample " + std::to_string(i));
    const run_result ln = run(exe, "sample-times --sampler logit-normal --m 0.5 --s 2 --n 50 --seed 4");
    wbwam::pcg32 g2(4);
    const wbwam::logit_normal_sampler lns(0.5, 2.0);
    const std::vector<double> lt = array_of(ln.out, "times");
    check(
        lt.size() == 50 && lt[49] ==
                               [&] {
                                 wbwam::sigma_time last;
                                 for (int i = 0; i < 50; ++i) last = lns.sample(g2);
                                 return last.value();
                               }(),
        "logit-normal draws: " + ln.out.substr(0, 200));
    const run_result gr = run(exe, "sample-times --sampler beta-gr00t --n 10 --seed 1");
    check(gr.out.find("\"convention\": \"data_at_one\"") != std::string::npos, "gr00t convention is reported");
    for (const char* ok : {"uniform", "beta-openpi"})
      check(run(exe, std::string("sample-times --sampler ") + ok + " --n 5").status == 0, std::string("sampler ") + ok);
  }
  {  // errors: non-zero exit and a message naming what was expected
    const auto rejects = [&](const std::string& args, const std::string& needle) {
      const run_result r = run(exe, args);
      check(r.status != 0 && r.out.find(needle) != std::string::npos,
            "'" + args + "' rejected with '" + needle + "': " + r.out);
    };
    rejects("sample-times --sampler gaussian --n 5", "expected one of shifted, uniform");
    rejects("sample-times --sampler uniform --shift 5 --n 5", "unknown option --shift");
    rejects("sample-times --sampler shifted --m 1", "unknown option --m");
    rejects("sample-times --sampler shifted --shift 0", "expected a finite shift > 0, got 0");
    rejects("sample-times --sampler shifted --n 0", "expected an integer in [1");
    rejects("schedule --steps 0", "expected an integer in [1");
    rejects("schedule --shift -1", "expected a finite shift > 0, got -1");
    rejects("schedule --grid cosine", "expected 'shifted' or 'linear'");
    rejects("schedule --bogus 1", "unknown option --bogus");
    rejects("weight --sigma 1.5", "expected a value in [0, 1], got 1.5");
    rejects("weight --sigma nan", "expected a finite number");
    rejects("weight", "missing required option --sigma");
  }
  if (failures)
    std::cerr << failures << " check(s) failed\n";
  else
    std::cout << "flow CLI: all checks passed\n";
  return failures ? 1 : 0;
}
