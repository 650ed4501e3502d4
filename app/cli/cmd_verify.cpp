// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa verify`: simulate a whole job on one stock and compare with the model (issue 5),
// and `fresa bench verify`, its benchmark on the kitten job.
#include "cli/args.hpp"
#include "cli/commands.hpp"
#include "fresa/cam/job.hpp"
#include "fresa/cam/verify.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"
#include "fresa/machine/profile.hpp"
#include "fresa/machine/tool_library.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <string>
#include <thread>

#include <unistd.h>

namespace fresa::cli {

namespace {

/// Exit code of a job that fails verification (issue 5): 0 passed, 1 bad input, 2 usage.
constexpr int kVerificationFailed = 3;

struct VerifyCliParams {
    std::string output;  ///< empty: JOB_DIR/verify
    std::string model;   ///< empty: the plan's segmentation.ply
};

const core::ParamTable<VerifyCliParams>& verifyCliTable()
{
    static const core::ParamTable<VerifyCliParams> t{
        {"output", &VerifyCliParams::output, "report folder (-o; default JOB_DIR/verify): report.html, verify.json, simulated.stl"},
        {"model", &VerifyCliParams::model,
         "target model in the plan's model frame (default: PLAN_DIR/segmentation.ply of the job)"},
    };
    return t;
}

/// Peak resident memory of this process (VmHWM), bytes; 0 when unknown.
std::size_t peakMemory()
{
    std::ifstream in("/proc/self/status");
    std::string line;
    while (std::getline(in, line))
        if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;
    return 0;
}

void printSummary(const cam::VerifyResult& r, const cam::VerifyParams& p)
{
    std::size_t total = 0;
    for (auto c : r.findingCounts) total += c;
    std::printf("  %zu moves simulated; removed %.0f of %.0f mm^3\n", r.moves, r.stockVolume - r.finalVolume, r.stockVolume);
    std::printf("  within +-%.3g mm: %.2f %% of the reachable surface (%.2f %% of all; %.1f mm^2 declared unreachable)\n",
                p.tolerance, r.reachableWithinShare, r.withinShare, r.declaredUnreachable);
    std::printf("  deepest gouge %.4f mm (limit %.3g), gouged %.1f mm^2\n", r.maxGouge, p.maxGouge, r.gougeArea);
    std::printf("  leftover %.1f mm^2: %.1f on faces the job declares unreachable, %.1f elsewhere (real misses; %s rule)\n",
                r.leftoverArea, r.declaredLeftoverArea, r.realLeftoverArea, r.reachByFaces ? "per-face" : "area");
    for (const auto& l : r.leftover)
        std::printf("    leftover facing setup %d (%s): %.1f mm^2 (%.1f real), up to %.3f mm, centred at x %.1f mm\n",
                    l.setup, l.name.c_str(), l.area, l.realArea, l.maxDeviation, l.centroid.x());
    std::printf("  findings: %zu\n", total);
    std::size_t shown = 0;
    for (const auto& f : r.findings) {
        if (++shown > 20) {
            std::printf("    ... (see verify.json)\n");
            break;
        }
        std::printf("    %s:%d: %s: %s\n", f.program.c_str(), f.line, cam::findingKindName(f.kind), f.message.c_str());
    }
}

/// Prints each new stage with the time since the start (the benchmark's live trace).
class StageClock final : public core::Progress {
public:
    StageClock() : start_(std::chrono::steady_clock::now()) {}

protected:
    void onReport(double, std::string_view stage) override
    {
        if (stage == last_) return;
        last_ = std::string(stage);
        const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
        std::printf("    %7.2f s  %s\n", t, last_.c_str());
        std::fflush(stdout);
    }

private:
    std::chrono::steady_clock::time_point start_;
    std::string last_;
};

} // namespace

const std::vector<core::ParamInfo>& verifyParams()
{
    static const auto p = [] {
        auto v = verifyCliTable().infos();
        for (auto& i : cam::verifyParamTable().infos()) v.push_back(std::move(i));
        return v;
    }();
    return p;
}

int runVerify(const std::vector<std::string>& words, const GuiLauncher&)
{
    const ParsedArgs args = parseArgs(words, verifyParams());
    VerifyCliParams cli;
    cam::VerifyParams params;
    for (const auto& [name, value] : applyFlags(verifyCliTable(), cli, args)) {
        if (!cam::verifyParamTable().contains(name)) throw core::UsageError("unknown option --" + name);
        cam::verifyParamTable().set(params, name, value);
    }
    if (args.positional.size() != 1) throw core::UsageError("expected one JOB_DIR; usage: fresa verify JOB_DIR [-o DIR]");
    const std::filesystem::path jobDir = args.positional.front();
    const std::filesystem::path out = cli.output.empty() ? jobDir / "verify" : std::filesystem::path(cli.output);

    std::filesystem::path resources;
    try {
        resources = machine::resourcesDir();
    } catch (const core::InputError&) {
        resources.clear();  // runVerify notes that travel was not checked
    }
    const cam::VerifyInput input = cam::readVerifyInput(jobDir, cli.model, resources);
    core::TerminalProgress progress;
    const cam::VerifyResult result = cam::runVerify(input, params, progress);
    cam::writeVerifyReport(input, params, result, out);
    progress.finish();
    std::printf("verify %s -> %s: %s\n", jobDir.string().c_str(), out.string().c_str(),
                result.passed ? "PASSED" : "FAILED");
    printSummary(result, params);
    return result.passed ? Success : kVerificationFailed;
}

int runBenchVerify(const std::string& dataDir, double resolution)
{
    using Clock = std::chrono::steady_clock;
    std::printf("fresa bench verify  (%u threads)\n", std::max(1u, std::thread::hardware_concurrency()));
    // --data JOB_DIR benchmarks an existing job folder instead of making the kitten job.
    const bool existingJob = std::filesystem::is_regular_file(std::filesystem::path(dataDir) / "job.json");
    const std::filesystem::path kitten = std::filesystem::path(dataDir) / "kitten.obj";
    if (!existingJob && !std::filesystem::exists(kitten)) {
        std::printf("  %s not found: give --data DIR with the shared models\n", kitten.string().c_str());
        return BadInput;
    }
    // The kitten job with the paper's set-up (height 70 mm, stock 72 x 88 mm), in a temp folder.
    const auto dir = existingJob ? std::filesystem::path(dataDir)
                                 : std::filesystem::temp_directory_path() /
                                       ("fresa-bench-verify-" + std::to_string(::getpid()));
    if (!existingJob) std::filesystem::remove_all(dir);
    core::NullProgress np;
    const auto t0 = Clock::now();
    if (!existingJob) {
        const core::Mesh mesh = core::readMesh(kitten);
        cam::PlanParams pp;
        pp.prepare.modelHeight = 70;
        pp.prepare.stockDiameter = 72;
        pp.prepare.stockLength = 88;
        const cam::Plan plan = cam::runPlan(mesh, pp, np);
        cam::writePlan(plan, pp, {kitten.string(), ""}, dir / "plan");
        const auto resources = machine::resourcesDir();
        const auto profile = machine::loadProfileByName("stepcraft-2840-4th-axis", resources);
        const auto tools = machine::loadToolLibrary(resources / "tools" / "tools.json");
        cam::JobPlan jp = cam::jobPlanFrom(plan, pp, {kitten.string(), ""});
        jp.planDir = "plan";
        const cam::Job job = cam::runJob(jp, {}, profile, tools, np);
        cam::writeJob(job, jp, {}, gcode::parseDialect(profile.post), profile, dir);
    }
    const double jobSecs = std::chrono::duration<double>(Clock::now() - t0).count();
    const std::size_t memBefore = peakMemory();
    cam::VerifyParams params;
    params.resolution = resolution;
    const auto t1 = Clock::now();
    const cam::VerifyInput input = cam::readVerifyInput(dir, {}, machine::resourcesDir());
    StageClock clock;
    const cam::VerifyResult r = cam::runVerify(input, params, clock);
    const double secs = std::chrono::duration<double>(Clock::now() - t1).count();
    double simSecs = 0;
    for (const auto& p : r.programs) simSecs += p.seconds;
    if (existingJob)
        std::printf("  job %s: %zu programs, %zu moves\n", dir.string().c_str(), r.programs.size(), r.moves);
    else
        std::printf("  kitten job (70 mm, stock 72 x 88 mm) made in %.1f s: %zu programs, %zu moves\n", jobSecs,
                    r.programs.size(), r.moves);
    for (const auto& p : r.programs)
        std::printf("    %-22s %8zu moves %7.2f s  %8.0f moves/s  %9.0f mm^3 removed\n", p.program.c_str(), p.moves,
                    p.seconds, p.moves / std::max(p.seconds, 1e-9), p.removedVolume);
    std::printf("  verify at %.3g mm: %.2f s in all (simulation %.2f s = %.0f moves/s; mesh + deviation + reading %.2f s)\n",
                resolution, secs, simSecs, r.moves / std::max(simSecs, 1e-9), secs - simSecs);
    std::printf("  dexel stock %.0f MB; peak memory (VmHWM) %.0f MB (%.0f MB before verify)\n", r.memoryBytes / 1e6,
                peakMemory() / 1e6, memBefore / 1e6);
    printSummary(r, params);
    const double cells = 72.0 / 0.35;
    std::printf("  resolution: %.3g mm rays vs CAMotics 'very high' ~0.35 mm cells for this blank (%.0f x finer linear; "
                "%.0f cells across the diameter vs %.0f)\n",
                resolution, 0.35 / resolution, 72.0 / resolution, cells);
    std::printf("  target: <= 60 s and <= 4 GiB peak\n");
    if (!existingJob) std::filesystem::remove_all(dir);
    return Success;
}

} // namespace fresa::cli
