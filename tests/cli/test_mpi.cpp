// btfkit-mpi under mpirun: the texel rows split across 2 and 3 processes (on this machine) build
// the model one process builds, from a rectified set (each process decodes its slab of every
// image) and from a .btf file; an error in the processes ends them all; other commands refused.
#ifdef BTFKIT_MPI_BINARY
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "support/run_btfkit.hpp"
#include "support/synthesis_gap.hpp"
#include "support/temp_dir.hpp"
#include "support/ubo_btf_writer.hpp"

using Catch::Matchers::Contains;
namespace fs = std::filesystem;
using btfkit::test::CommandResult;

namespace {

// mpirun -np N btfkit-mpi ARGS (as root, Open MPI must be told it may; --oversubscribe: more
// processes than this machine's 2 cores).
CommandResult mpirun(int processes, const std::string& args, const fs::path& scratch) {
  const fs::path out = scratch / "stdout.txt", err = scratch / "stderr.txt";
  const std::string cmd = "OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 " + std::string(BTFKIT_MPIEXEC) +
                          " -np " + std::to_string(processes) + " --oversubscribe " + BTFKIT_MPI_BINARY + " " + args +
                          " >" + out.string() + " 2>" + err.string();
  const int status = std::system(cmd.c_str());
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, btfkit::test::slurp(out), btfkit::test::slurp(err)};
}

void check_same_model(const nlohmann::json& a, const nlohmann::json& b) {
  for (const char* mode : {"illum", "view"})
    for (size_t k = 0; k < a["singular_values"][mode].size(); ++k)
      CHECK(b["singular_values"][mode][k].get<double>() ==
            Approx(a["singular_values"][mode][k].get<double>()).epsilon(1e-5).margin(1e-6 * a["singular_values"][mode][0].get<double>()));
  CHECK(b["relative_error"].get<double>() == Approx(a["relative_error"].get<double>()).epsilon(1e-5));
  CHECK(b["filled_values"] == a["filled_values"]);
}

}  // namespace

TEST_CASE("mpirun -np 2 and -np 3 build the model of one process", "[cli][model][mpi]") {
  btfkit::test::TempDir dir("cli-mpi");
  REQUIRE(btfkit::test::run_btfkit("sim --out " + (dir / "s").string() +
                                       " --views 3 --lights 5 --width 480 --height 360 --supersampling 1 --texels-per-mm 2 -q",
                                   dir.path).code == 0);
  REQUIRE(btfkit::test::run_btfkit("rectify " + (dir / "s").string() + " --out " + (dir / "r").string() + " -q", dir.path).code == 0);
  const std::string set = (dir / "r").string(), ranks = " --ranks 0,3,2 --json -q";
  const auto one = btfkit::test::run_btfkit("build " + set + " --out " + (dir / "one.btfm").string() + ranks, dir.path);
  REQUIRE(one.code == 0);
  const auto j1 = nlohmann::json::parse(one.out);
  for (int n : {2, 3}) {
    INFO(n << " processes");
    std::string name = "p";  // appended, not concatenated: GCC 12 warns falsely at -O3
    name += std::to_string(n);
    const fs::path model = dir / (name + ".btfm");
    const auto r = mpirun(n, "build " + set + " --out " + model.string() + ranks, dir.path);
    INFO(r.err);
    REQUIRE(r.code == 0);
    const auto j = nlohmann::json::parse(r.out);  // one report, the first process's
    CHECK(j["memory"]["processes"] == n);
    check_same_model(j1, j);
    CHECK(btfkit::test::synthesis_gap(dir / "one.btfm", model, dir.path) < 1e-5);
  }
  SECTION("a .btf file, each process decoding its slab") {
    btfkit::test::write_ubo_btf(dir / "m.btf", btfkit::test::random_ubo_spec(6, 7, 20, 30, {{2, 3}, {2, 2}, {2, 2}}, 0, 4));
    const auto a = btfkit::test::run_btfkit("build " + (dir / "m.btf").string() + " --out " + (dir / "a.btfm").string() + ranks, dir.path);
    const auto b = mpirun(3, "build " + (dir / "m.btf").string() + " --out " + (dir / "b.btfm").string() + ranks, dir.path);
    REQUIRE(a.code == 0);
    REQUIRE(b.code == 0);
    check_same_model(nlohmann::json::parse(a.out), nlohmann::json::parse(b.out));
    CHECK(btfkit::test::synthesis_gap(dir / "a.btfm", dir / "b.btfm", dir.path) < 1e-5);
  }
  SECTION("an error ends every process, and only build runs across processes") {
    std::ofstream(dir / "bad.btf") << "!FMF12FCER and then nothing";
    const auto bad = mpirun(2, "build " + (dir / "bad.btf").string() + " --out " + (dir / "x.btfm").string(), dir.path);
    CHECK(bad.code != 0);
    CHECK_THAT(bad.err, Contains("bad.btf: has the signature '!FMF12FCER'"));
    CHECK_FALSE(fs::exists(dir / "x.btfm"));
    const auto sim = mpirun(2, "sim --out " + (dir / "s2").string() + " -q", dir.path);
    CHECK(sim.code != 0);
    CHECK_THAT(sim.err, Contains("btfkit-mpi runs 'build' across processes; run the other commands with btfkit"));
    CHECK_FALSE(fs::exists(dir / "s2"));
  }
}
#endif
