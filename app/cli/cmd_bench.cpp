// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa bench`: benchmarks that print figures (the tests check correctness only).
#include "cli/args.hpp"
#include "cli/cmd_bench_send.hpp"
#include "cli/commands.hpp"
#include "fresa/composer/character_io.hpp"
#include "fresa/composer/compose.hpp"
#include "fresa/core/check.hpp"
#include "fresa/core/demo_model.hpp"
#include "fresa/core/io.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <thread>
#include <unistd.h>

namespace fresa::cli {

namespace {

struct BenchParams {
    int lines = 20000;        ///< send: lines of the generated program
    int baud = 115200;        ///< send: simulated link rate (10 bits per byte)
    int triangles = 1000000;  ///< size of the generated binary STL
    int repeat = 5;           ///< runs per case; the best and the median are printed
    std::string data = "../shared/data/meshes";
};

const core::ParamTable<BenchParams>& benchTable()
{
    static const core::ParamTable<BenchParams> t{
        {"lines", &BenchParams::lines, "", 100, 10000000, "send: lines of the generated 4-axis program"},
        {"baud", &BenchParams::baud, "", 1200, 4000000, "send: simulated serial link rate"},
        {"triangles", &BenchParams::triangles, "", 1000, 50000000, "io: triangles of the generated binary STL"},
        {"repeat", &BenchParams::repeat, "", 1, 1000, "runs per case (best and median are printed)"},
        {"data", &BenchParams::data, "folder with the shared test models (kitten.obj ...)"},
    };
    return t;
}

struct Timing {
    double best = 0, median = 0;
};

Timing timeRuns(int repeat, const std::function<void()>& fn)
{
    std::vector<double> t;
    for (int i = 0; i < repeat; ++i) {
        const auto start = std::chrono::steady_clock::now();
        fn();
        t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
    }
    std::sort(t.begin(), t.end());
    return {t.front(), t[t.size() / 2]};
}

long peakRssMiB()
{
    // VmHWM in /proc/self/status: the peak resident set of this process.
    if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
        char line[256];
        long kb = -1;
        while (std::fgets(line, sizeof line, f))
            if (std::sscanf(line, "VmHWM: %ld kB", &kb) == 1) break;
        std::fclose(f);
        return kb / 1024;
    }
    return -1;
}

void benchRead(const std::filesystem::path& file, int repeat)
{
    const double mb = static_cast<double>(std::filesystem::file_size(file)) / 1e6;
    std::size_t faces = 0;
    const Timing t = timeRuns(repeat, [&] { faces = core::readMesh(file).faceCount(); });
    std::printf("  read  %-28s %8.2f MB %9zu faces  best %7.3f s  median %7.3f s  %7.1f MB/s  (target >= 50 MB/s)\n",
                file.filename().c_str(), mb, faces, t.best, t.median, mb / t.best);
}

void benchCheck(const std::filesystem::path& file, int repeat)
{
    const core::Mesh mesh = core::readMesh(file);
    const Timing t = timeRuns(repeat, [&] { (void)core::checkMesh(mesh); });
    std::printf("  check %-28s %9zu faces (with self-intersections)  best %7.3f s  median %7.3f s\n",
                file.filename().c_str(), mesh.faceCount(), t.best, t.median);
}

} // namespace

const std::vector<core::ParamInfo>& benchParams()
{
    static const auto p = benchTable().infos();
    return p;
}

namespace {

/// `fresa bench compose`: the SkinMixer pipeline per operation on the Debian test
/// characters (assimp-testmodels), with the stage times of seed Table 4.1 (FE fields, SB
/// surface and stitching, BQ quadrangulation, WB weights) and the process's peak memory.
int runBenchCompose()
{
    namespace c = fresa::composer;
    const std::filesystem::path dir = "/usr/share/assimp/models/X";
    const std::filesystem::path bcnFile = dir / "BCN_Epileptic.X", wusonFile = dir / "Testwuson.X";
    for (const auto& f : {bcnFile, wusonFile})
        if (!std::filesystem::exists(f)) throw core::InputError(f, "not found (Debian package assimp-testmodels)");
    const c::Character bcn = c::loadCharacter(bcnFile), wuson = c::loadCharacter(wusonFile);
    struct Case {
        const char* what;
        std::vector<c::Character> inputs;
        std::vector<c::ComposeOperation> ops;
    };
    const auto joint = [](const c::Character& ch, const char* name) {
        const int j = c::findJoint(ch, name);
        if (j < 0) throw core::InputError(std::string("bench compose: no joint ") + name + " in " + ch.name);
        return j;
    };
    const auto op = [](c::Operation o, int input, int j, int donor = -1, int donorJoint = -1) {
        c::ComposeOperation x;
        x.operation = o;
        x.input = input;
        x.joint = j;
        x.donorInput = donor;
        x.donorJoint = donorJoint;
        return x;
    };
    std::vector<Case> cases;
    cases.push_back({"remove BCN B_Knee_Left", {bcn}, {op(c::Operation::Remove, 0, joint(bcn, "B_Knee_Left"))}});
    cases.push_back({"detach Testwuson Spine_Front05", {wuson}, {op(c::Operation::Detach, 0, joint(wuson, "Spine_Front05"))}});
    cases.push_back({"replace BCN knee <- BCN knee", {bcn, bcn},
                     {op(c::Operation::Replace, 0, joint(bcn, "B_Knee_Left"), 1, joint(bcn, "B_Knee_Left"))}});
    cases.push_back({"replace Testwuson HindLeg_L_02 <- BCN knee", {wuson, bcn},
                     {op(c::Operation::Replace, 0, joint(wuson, "HindLeg_L_02"), 1, joint(bcn, "B_Knee_Left"))}});
    std::printf("fresa bench compose  (seed Table 4.1 columns; paper: laptop i7, 4.1-15.6 s per composition)\n");
    std::printf("  %-44s %7s %7s %7s %7s %8s %9s\n", "operation", "FE s", "SB s", "BQ s", "WB s", "total s", "peak MiB");
    for (Case& k : cases) {
        core::NullProgress quiet;
        const c::ComposeResult r = c::compose(std::move(k.inputs), k.ops, {}, quiet);
        const c::StageTimes& t = r.statistics.times;
        std::printf("  %-44s %7.2f %7.2f %7.2f %7.2f %8.2f %9.0f\n", k.what, t.selection + t.fields, t.surface,
                    t.quadrangulation, t.weights, t.total, static_cast<double>(r.statistics.peakMemoryBytes) / 1048576.0);
    }
    std::printf("  paper (FE/SB/BQ/WB/total s): Elephant-Timmy 1.5/2.1/1.9/1.0/6.5, Timmy-Crypto leg 0.8/1.4/1.2/0.7/4.1,\n"
                "  Crypto-Zlorp 1.1/1.9/1.4/0.9/5.3 (target: <= half). BQ is 0: quadrangulation (4.2.5) is not done yet.\n");
    return Success;
}

/// `fresa bench ui`: the window plans the kitten in the background (seed defaults) while a
/// 10 ms timer measures how late the UI thread answers (GuiOptions::latencyReport). Needs a
/// display: run it under `xvfb-run -a`.
int runBenchUi(const std::string& data, const GuiLauncher& gui)
{
    if (!gui) throw core::UsageError("fresa bench ui needs the GUI (this fresa was built with FRESA_BUILD_GUI=OFF)");
    const std::filesystem::path kitten = std::filesystem::path(data) / "kitten.obj";
    if (!std::filesystem::exists(kitten)) throw core::InputError(kitten, "not found (give the shared models with --data DIR)");
    app::GuiOptions options;
    options.openFile = kitten.string();
    options.runPlan = true;
    options.workspace = "plan";
    options.latencyReport = true;
    const std::filesystem::path shot =
        std::filesystem::temp_directory_path() / ("fresa-bench-ui-" + std::to_string(::getpid()) + ".png");
    options.screenshot = shot.string();
    std::printf("fresa bench ui: planning %s in the window (seed defaults)\n", kitten.string().c_str());
    std::fflush(stdout);
    static char program[] = "fresa";
    char* argv[] = {program, nullptr};
    const int code = gui(1, argv, options);
    std::error_code ignored;
    std::filesystem::remove(shot, ignored);
    return code;
}

} // namespace

int runBench(const std::vector<std::string>& words, const GuiLauncher& gui)
{
    const ParsedArgs args = parseArgs(words, benchParams());
    BenchParams p;
    applyFlags(benchTable(), p, args);
    const std::string what = args.positional.empty() ? "io" : args.positional.front();
    if (what == "plan") return runBenchPlan(p.data);
    if (what == "job") return runBenchJob(p.data);
    if (what == "verify") return runBenchVerify(p.data);
    if (what == "send") return runBenchSend(p.lines, p.baud);
    if (what == "ui") return runBenchUi(p.data, gui);
    if (what == "compose") return runBenchCompose();
    if (what != "io")
        throw core::UsageError("unknown benchmark '" + what + "'; available: io, plan, job, verify, send, ui, compose");

    std::printf("fresa bench io  (%d runs per case, %u hardware threads)\n", p.repeat,
                std::max(1u, std::thread::hardware_concurrency()));
    const std::filesystem::path data = p.data;
    const std::filesystem::path kitten = data / "kitten.obj";
    if (std::filesystem::is_regular_file(kitten)) {
        benchRead(kitten, p.repeat);
    } else {
        std::printf("  (skipping kitten.obj: %s not found; pass --data DIR)\n", kitten.c_str());
    }

    // A generated binary STL of about p.triangles triangles: the demo figurine, finely
    // tessellated (each ring of n segments gives 2n triangles).
    core::DemoFigurineParams fig;
    fig.segments = 1000;
    fig.rings = std::max(8, p.triangles / (2 * fig.segments) + 1);
    const core::Mesh big = core::makeDemoFigurine(fig);
    const std::filesystem::path tmp =
        std::filesystem::temp_directory_path() / ("fresa-bench-" + std::to_string(::getpid()) + ".stl");
    core::writeMesh(big, tmp);
    try {
        benchRead(tmp, p.repeat);
    } catch (...) {
        std::filesystem::remove(tmp);
        throw;
    }
    std::filesystem::remove(tmp);
    if (std::filesystem::is_regular_file(kitten)) benchCheck(kitten, p.repeat);
    std::printf("  peak memory %ld MiB\n", peakRssMiB());
    return Success;
}

} // namespace fresa::cli
