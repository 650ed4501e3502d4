// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa job`: the whole 4-axis job (programs, setup sheet, job.json) from a model or a
// plan folder, and `fresa bench job`, its benchmark (issue 4).
#include "cli/args.hpp"
#include "cli/commands.hpp"
#include "fresa/cam/drop_cutter.hpp"
#include "fresa/cam/job.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/hash.hpp"
#include "fresa/core/io.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <thread>

namespace fresa::cli {

namespace {

struct JobCliParams {
    std::string output;
    std::string post;     ///< empty: the machine's
    std::string machine = "stepcraft-2840-4th-axis";
    std::string tools;    ///< empty: resources/tools/tools.json
    std::string model;    ///< with a plan folder: the model it must come from
};

const core::ParamTable<JobCliParams>& jobCliTable()
{
    static const core::ParamTable<JobCliParams> t{
        {"output", &JobCliParams::output, "output folder (-o): NN-<setup>.<ext>, setup-sheet.html, job.json"},
        {"post", &JobCliParams::post, "G-code dialect: uccnc, grblhal, grbl or linuxcnc (default: the machine's)"},
        {"machine", &JobCliParams::machine, "machine profile name (resources/machines/NAME.json)"},
        {"tools", &JobCliParams::tools, "tool library file (default: resources/tools/tools.json)"},
        {"model", &JobCliParams::model, "with a plan folder: check that the plan was made from this model file"},
    };
    return t;
}

} // namespace

const std::vector<core::ParamInfo>& jobParams()
{
    static const auto p = [] {
        auto v = jobCliTable().infos();
        for (auto& i : cam::jobParameterInfos()) v.push_back(std::move(i));
        for (auto& i : cam::planParameterInfos()) v.push_back(std::move(i));
        return v;
    }();
    return p;
}

int runJob(const std::vector<std::string>& words, const GuiLauncher&)
{
    const ParsedArgs args = parseArgs(words, jobParams());
    JobCliParams cli;
    cam::JobParams params;
    cam::PlanParams planParams;
    bool planFlags = false;
    for (const auto& [name, value] : applyFlags(jobCliTable(), cli, args)) {
        if (cam::setJobParameter(params, name, value)) continue;
        if (cam::setPlanParameter(planParams, name, value)) {
            planFlags = true;
            continue;
        }
        throw core::UsageError("unknown option --" + name);
    }
    if (args.positional.size() != 1) throw core::UsageError("expected one MODEL or PLAN_DIR; usage: fresa job MODEL|PLAN_DIR -o DIR");
    if (cli.output.empty()) throw core::UsageError("give the output folder with -o DIR");
    const std::string input = args.positional.front();

    const auto resources = machine::resourcesDir();
    const machine::MachineProfile profile = machine::loadProfileByName(cli.machine, resources);
    const machine::ToolLibrary tools =
        machine::loadToolLibrary(cli.tools.empty() ? resources / "tools" / "tools.json" : std::filesystem::path(cli.tools));
    const gcode::Dialect dialect = gcode::parseDialect(cli.post.empty() ? profile.post : cli.post);

    core::TerminalProgress progress;
    cam::JobPlan jp;
    if (std::filesystem::is_directory(input)) {
        if (planFlags) throw core::UsageError("planning options do not apply to a plan folder; re-plan with `fresa plan` instead");
        jp = cam::readJobPlan(input);
        {
            std::error_code ec;
            const auto rel = std::filesystem::relative(std::filesystem::absolute(input),
                                                       std::filesystem::absolute(cli.output), ec);
            jp.planDir = ec || rel.empty() ? std::filesystem::absolute(input).lexically_normal().string() : rel.string();
        }
        if (!cli.model.empty()) {
            const std::string sha = core::sha256File(cli.model);
            if (sha != jp.sourceSha256)
                throw core::InputError(input, "this plan was made from another model (" + jp.source + ", sha256 " +
                                                  jp.sourceSha256.substr(0, 12) + "...), not from " + cli.model);
        }
    } else {
        if (!cli.model.empty()) throw core::UsageError("--model only applies to a plan folder");
        const core::Mesh mesh = core::readMesh(input, {}, &progress);
        const cam::PlanSource source{input, core::sha256File(input)};
        cam::Plan plan;
        {
            core::SubProgress sub(progress, 0.0, 0.3);
            plan = cam::runPlan(mesh, planParams, sub);
        }
        const auto planDir = std::filesystem::path(cli.output) / "plan";
        cam::writePlan(plan, planParams, source, planDir);
        jp = cam::jobPlanFrom(plan, planParams, source);
        jp.planSha256 = core::sha256File(planDir / "plan.json");
        jp.planDir = "plan";
    }
    cam::Job job;
    {
        core::SubProgress sub(progress, std::filesystem::is_directory(input) ? 0.0 : 0.3, 1.0);
        job = cam::runJob(jp, params, profile, tools, sub);
    }
    cam::writeJob(job, jp, params, dialect, profile, cli.output);
    progress.finish();

    std::printf("job of %s -> %s  (%s, %s, %s)\n", input.c_str(), cli.output.c_str(), profile.name.c_str(),
                std::string(gcode::dialectName(dialect)).c_str(), params.material.c_str());
    for (std::size_t i = 0; i < job.setups.size(); ++i) {
        const auto& s = job.setups[i];
        std::size_t moves = 0;
        for (const auto& op : s.operations) moves += op.path.moves.size();
        std::printf("  %02zu %-12s %-58s %7.1f min  %7zu moves\n", i + 1, s.name.c_str(), s.title.c_str(),
                    s.estimatedSeconds / 60.0, moves);
    }
    std::printf("  total estimated machining time: %.1f min (motion planner, %s accelerations)\n",
                job.estimatedSeconds / 60.0, profile.name.c_str());
    std::printf("  computed in %.2f s (roughing %.2f, finishing %.2f, rest stock %.2f, programs %.2f); %zu drop-cutter samples\n",
                job.timings.total, job.timings.roughing, job.timings.finishing, job.timings.rest, job.timings.programs,
                job.dropSamples);
    for (const auto& w : job.warnings) std::printf("  warning: %s\n", w.c_str());
    std::printf("  outputs: %s/NN-<setup>%s, setup-sheet.html, job.json\n", cli.output.c_str(),
                std::string(gcode::fileExtension(dialect)).c_str());
    return Success;
}

int runBenchJob(const std::string& dataDir)
{
    using Clock = std::chrono::steady_clock;
    const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
    std::printf("fresa bench job  (%u threads)\n", threads);
    const std::filesystem::path kitten = std::filesystem::path(dataDir) / "kitten.obj";
    if (!std::filesystem::exists(kitten)) {
        std::printf("  %s not found: give --data DIR with the shared models\n", kitten.string().c_str());
        return BadInput;
    }
    const core::Mesh mesh = core::readMesh(kitten);

    // Drop-cutter points per second: a 3 mm ball on the kitten subdivided past 100 K triangles.
    {
        core::Mesh fine;
        fine.vertices = mesh.vertices;
        for (const auto& t : mesh.triangles()) {
            const core::Index a = t[0], b = t[1], c = t[2];
            const core::Index ab = fine.addVertex((mesh.vertices[a] + mesh.vertices[b]) / 2);
            const core::Index bc = fine.addVertex((mesh.vertices[b] + mesh.vertices[c]) / 2);
            const core::Index ca = fine.addVertex((mesh.vertices[c] + mesh.vertices[a]) / 2);
            fine.addTriangle(a, ab, ca);
            fine.addTriangle(ab, b, bc);
            fine.addTriangle(ca, bc, c);
            fine.addTriangle(ab, bc, ca);
        }
        // Scale to the paper's kitten size (70 mm tall).
        const auto box = fine.bounds();
        const double s = 70.0 / box.size().maxCoeff();
        for (auto& v : fine.vertices) v = (v - box.centre()) * s;
        const auto t0 = Clock::now();
        const cam::DropCutter dc(fine);
        const double build = std::chrono::duration<double>(Clock::now() - t0).count();
        const auto b = fine.bounds();
        const double step = 0.1;
        const int nx = static_cast<int>((b.max.x() - b.min.x()) / step), ny = static_cast<int>((b.max.y() - b.min.y()) / step);
        const auto t1 = Clock::now();
        const auto z = dc.dropGrid(cam::ballCutter(3.0), b.min.x(), b.min.y(), step, nx, ny, b.min.z() - 10);
        const double secs = std::chrono::duration<double>(Clock::now() - t1).count();
        std::printf("  drop-cutter, 3 mm ball, %zu triangles: %zu points in %.3f s = %.0f points/s (index %.3f s)\n",
                    dc.triangleCount(), z.size(), secs, z.size() / secs, build);
        std::printf("    target >= 100,000 points/s; OpenCAMLib's batch drop-cutter: ~2,000 points/s on such a mesh\n");
    }

    // The whole kitten job with the paper's set-up: height 70 mm, stock Ø72 x 88 mm.
    {
        cam::PlanParams pp;
        pp.prepare.modelHeight = 70;
        pp.prepare.stockDiameter = 72;
        pp.prepare.stockLength = 88;
        core::NullProgress np;
        const auto t0 = Clock::now();
        const cam::Plan plan = cam::runPlan(mesh, pp, np);
        const double planSecs = std::chrono::duration<double>(Clock::now() - t0).count();
        const auto resources = machine::resourcesDir();
        const auto profile = machine::loadProfileByName("stepcraft-2840-4th-axis", resources);
        const auto tools = machine::loadToolLibrary(resources / "tools" / "tools.json");
        const cam::JobPlan jp = cam::jobPlanFrom(plan, pp, {kitten.string(), ""});
        const cam::Job job = cam::runJob(jp, {}, profile, tools, np);
        std::printf("  kitten job (70 mm, stock Ø72 x 88 mm): %zu setups, toolpaths %.2f s (plan %.2f s before it)\n",
                    job.setups.size(), job.timings.total, planSecs);
        std::printf("    roughing %.2f s, finishing %.2f s, rest-stock simulation %.2f s, programs + estimates %.2f s\n",
                    job.timings.roughing, job.timings.finishing, job.timings.rest, job.timings.programs);
        for (const auto& s : job.setups) {
            std::size_t moves = 0;
            for (const auto& op : s.operations) moves += op.path.moves.size();
            std::printf("    %-12s %8zu moves, %6.1f min estimated\n", s.name.c_str(), moves, s.estimatedSeconds / 60);
        }
        std::printf("    target: the whole kitten job in <= 30 s\n");
    }
    return Success;
}

} // namespace fresa::cli
