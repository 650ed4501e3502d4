// SPDX-License-Identifier: GPL-3.0-or-later
// `fresa plan`: the 4-axis fabrication plan of a model (seed appendix A), and
// `fresa bench plan`, its benchmark against the paper's Table A.1.
#include "cli/args.hpp"
#include "cli/commands.hpp"
#include "fresa/cam/fabrication.hpp"
#include "fresa/cam/plan_report.hpp"
#include "fresa/cam/job.hpp"
#include "fresa/cam/plan.hpp"
#include "fresa/core/hash.hpp"
#include "fresa/core/io.hpp"

#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <optional>
#include <cstdio>
#include <thread>

namespace fresa::cli {

namespace {

struct PlanCliParams {
    std::string output;
    std::string axis;          ///< "x,y,z"; empty = search
    std::string saliencyFile;
    bool fabrication = false;
};

const core::ParamTable<PlanCliParams>& planCliTable()
{
    static const core::ParamTable<PlanCliParams> t{
        {"output", &PlanCliParams::output, "output folder (-o): plan.json, timings.json, segmentation.ply"},
        {"axis", &PlanCliParams::axis, "rotation axis x,y,z in the model's frame, instead of the search"},
        {"saliency-file", &PlanCliParams::saliencyFile, "per-face saliency (one value in [0,1] per line) to use"},
        {"fabrication", &PlanCliParams::fabrication,
         "also the fabrication sequence (seed A.3.5): setups/NN-<setup>/stock.stl and target.stl per setup "
         "(exact CGAL booleans, rounded to float and repaired at the end; byte-identical between runs; slow on "
         "dense models) and fabrication.json"},
    };
    return t;
}

core::Vec3 parseAxis(const std::string& text)
{
    core::Vec3 v;
    std::size_t start = 0;
    for (int i = 0; i < 3; ++i) {
        const std::size_t comma = text.find(',', start);
        if ((i < 2) != (comma != std::string::npos)) {
            throw core::UsageError("--axis: expected three numbers x,y,z, got '" + text + "'");
        }
        v[i] = core::parseNumber(text.substr(start, i < 2 ? comma - start : std::string::npos), "--axis");
        start = comma + 1;
    }
    if (v.norm() == 0.0) throw core::UsageError("--axis: the axis must not be zero");
    return v.normalized();
}

} // namespace

const std::vector<core::ParamInfo>& planParams()
{
    static const auto p = [] {
        auto v = planCliTable().infos();
        for (auto& i : cam::planParameterInfos()) v.push_back(std::move(i));
        for (auto& i : cam::fabricationParamTable().infos()) v.push_back(std::move(i));
        return v;
    }();
    return p;
}

int runPlan(const std::vector<std::string>& words, const GuiLauncher&)
{
    const ParsedArgs args = parseArgs(words, planParams());
    PlanCliParams cli;
    cam::PlanParams params;
    cam::FabricationParams fabrication;
    for (const auto& [name, value] : applyFlags(planCliTable(), cli, args)) {
        if (cam::setPlanParameter(params, name, value)) continue;
        bool known = false;
        for (const auto& info : cam::fabricationParamTable().infos()) known = known || info.name == name;
        if (!known) throw core::UsageError("unknown option --" + name);
        cam::fabricationParamTable().set(fabrication, name, value);
    }
    if (args.positional.size() != 1) throw core::UsageError("expected one MODEL; usage: fresa plan MODEL -o DIR");
    if (cli.output.empty()) throw core::UsageError("give the output folder with -o DIR");
    if (!cli.axis.empty()) params.userAxis = parseAxis(cli.axis);
    params.saliencyFile = cli.saliencyFile;
    const std::string file = args.positional.front();

    core::TerminalProgress progress;
    const core::Mesh mesh = core::readMesh(file, {}, &progress);
    const cam::PlanSource source{file, core::sha256File(file)};
    const cam::Plan plan = cam::runPlan(mesh, params, progress);
    cam::writePlan(plan, params, source, cli.output);
    std::optional<cam::Fabrication> fab;
    std::vector<cam::PlanReportSetup> reportSetups;
    if (cli.fabrication) {
        fab = cam::runFabrication(cam::jobPlanFrom(plan, params, source), fabrication, progress);
        const cam::FabricationFiles files = cam::writeFabrication(*fab, cli.output);
        nlohmann::ordered_json j;
        j["format"] = "fresa-fabrication";
        j["version"] = 1;
        j["plan"] = "plan.json";
        j["parameters"] = cam::fabricationParamTable().values(fabrication);
        j["setup_frame"] = files.frame;
        j["order_cost_mm2"] = fab->orderCost;
        j["wrong_direction_area_mm2"] = fab->wrongDirectionArea;
        j["setups"] = nlohmann::ordered_json::parse(cam::fabricationSetupsJson(*fab, files));
        if (!files.mold.empty())
            j["mold"] = {{"file", files.mold},
                         {"depth_mm", fab->moldDepth},
                         {"frame", "X and Y of the second end's setup frame (X = Y = 0 on the stock's axis), Z = 0 on "
                                   "the block's top face; the part stands in it first end down"}};
        j["warnings"] = fab->warnings;
        core::writeFileAtomically(std::filesystem::path(cli.output) / "fabrication.json", j.dump(2) + "\n");
        for (std::size_t k = 0; k < fab->setups.size(); ++k) {
            const cam::FabricationSetup& st = fab->setups[k];
            cam::PlanReportSetup rs;
            rs.name = st.name;
            rs.aDeg = st.aDeg;
            rs.charts = st.charts;
            rs.stock = st.stock;
            rs.target = st.target;
            rs.stockVolume = st.stockVolume;
            rs.targetVolume = st.targetVolume;
            if (k < files.setups.size()) {
                rs.stockFile = files.setups[k].stock;
                rs.targetFile = files.setups[k].target;
            }
            reportSetups.push_back(std::move(rs));
        }
    }
    progress.report(1.0, "report");
    cam::writePlanReport(plan, params, source, reportSetups, cli.output);
    progress.finish();

    const auto& a = plan.axis.axis;
    std::printf("plan of %s -> %s\n", file.c_str(), cli.output.c_str());
    std::printf("  model %.1f mm, stock Ø%g x %g mm (needs Ø%.1f x %.1f mm)\n", params.prepare.modelHeight,
                params.prepare.stockDiameter, params.prepare.stockLength, plan.fit.diameterNeeded, plan.fit.lengthNeeded);
    std::printf("  rotation axis (%.4f, %.4f, %.4f), score %.1f mm^2 (top %.1f, bottom %.1f, side %.1f)\n", a.x(),
                a.y(), a.z(), plan.axis.score, plan.axis.aTop, plan.axis.aBottom, plan.axis.aSide);
    std::printf("  regions: top %zu faces, bottom %zu faces, side %.1f mm^2; not visible %.2f mm^2 (%zu faces)\n",
                plan.axis.topFaces.size(), plan.axis.bottomFaces.size(), plan.sideArea, plan.neverVisibleArea,
                plan.neverVisibleFaces.size());
    const auto& seg = plan.segmentation;
    std::printf("  charts: %zu; milled from a direction that does not see them: %.2f mm^2 (%.2f %% of the surface)\n",
                seg.charts.size(), seg.nonVisibleArea,
                100.0 * seg.nonVisibleArea / plan.prepared.filtered.surfaceArea());
    for (const auto& c : seg.charts) {
        if (std::isnan(c.angleDeg) || c.direction >= static_cast<int>(plan.visibility.sideCount())) {
            std::printf("    #%d %-6s %9.1f mm^2 %6zu faces\n", c.id,
                        c.direction == static_cast<int>(plan.visibility.minusAxisIndex()) ? "top" : "bottom", c.area,
                        c.faces.size());
        } else {
            std::printf("    #%d A=%5.1f deg %9.1f mm^2 %6zu faces\n", c.id, c.angleDeg, c.area, c.faces.size());
        }
    }
    if (plan.boundary.lengthBefore > 0)
        std::printf("  boundary smoothing (A.3.3, Fig. A.8): chart boundaries %.1f -> %.1f mm, %zu faces kept whole\n",
                    plan.boundary.lengthBefore, plan.boundary.lengthAfter, plan.boundary.keptFaces);
    if (plan.recovery.restored.vertexCount() > 0)
        std::printf("  detail recovery (A.3.4): distance to the input mean %.3f %%, max %.3f %% of the bbox diagonal "
                    "(filtered %.3f %%, %.3f %%); %zu faces not visible from their chart's direction; %d sweeps\n",
                    100 * plan.recovery.meanDistance, 100 * plan.recovery.maxDistance,
                    100 * plan.recovery.filteredMeanDistance, 100 * plan.recovery.filteredMaxDistance,
                    plan.recovery.nonVisibleFaces.size(), plan.recovery.sweeps);
    for (const auto& w : plan.warnings) std::printf("  warning: %s\n", w.c_str());
    if (fab) {
        std::printf("  fabrication: %zu setups, order cost %.1f mm^2, milled from a non-planned direction %.1f mm^2\n",
                    fab->setups.size(), fab->orderCost, fab->wrongDirectionArea);
        for (const auto& st : fab->setups)
            std::printf("    %-12s stock %9.1f mm^3 -> target %9.1f mm^3\n", st.name.c_str(), st.stockVolume, st.targetVolume);
        for (const auto& w : fab->warnings) std::printf("  warning: %s\n", w.c_str());
    }
    std::printf("  outputs: %s/plan.json, timings.json, segmentation.ply, report.html%s\n", cli.output.c_str(),
                fab ? (fab->mold.faceCount() > 0 ? ", fabrication.json, setups/, mold.stl" : ", fabrication.json, setups/") : "");
    return Success;
}

namespace {

// The shared models and the settings of seed Table A.1 (../shared/data/README.md): the
// paper's timings in seconds for S (saliency), O (orientation), A (association), M.
struct PaperRow {
    const char* file;
    double modelHeight, stockDiameter, stockLength;
    double s, o, a, m;
    int charts;
};
constexpr PaperRow kTableA1[] = {
    {"kitten.obj", 70, 72, 88, 1.40, 8.48, 66.68, 17.06, 7},   {"david.obj", 54, 62, 86, 2.66, 14.70, 72.79, 19.93, 6},
    {"3holes.obj", 60, 60, 100, 0.77, 5.88, 23.71, 12.53, 6}, {"moai.obj", 60, 60, 100, 1.28, 9.00, 60.00, 13.77, 6},
    {"BU.obj", 60, 60, 100, 4.88, 19.14, 118.77, 21.99, 6},
};

long peakRssMiB()
{
    long kb = -1;
    if (std::FILE* f = std::fopen("/proc/self/status", "r")) {
        char line[256];
        while (std::fgets(line, sizeof line, f))
            if (std::sscanf(line, "VmHWM: %ld kB", &kb) == 1) break;
        std::fclose(f);
    }
    return kb / 1024;
}

} // namespace

int runBenchPlan(const std::string& dataDir)
{
    std::printf("fresa bench plan  (seed Table A.1 inputs; paper: 6-core i5-8600K; here: %u threads)\n",
                std::max(1u, std::thread::hardware_concurrency()));
    std::printf("  A = visibility + graph-cut segmentation + boundary smoothing (Fig. A.8);\n"
                "  M = detail recovery + fabrication sequence (seed A.3.5: embedding, order, exact booleans,\n"
                "  the per-setup stock/target meshes; default fabrication parameters, files not written).\n"
                "  Cells: here/paper seconds and paper / here; total: S+O+A+M here / paper.\n");
    std::printf("  %-11s %7s | %18s | %18s | %19s | %18s | %19s | %s\n", "model", "faces", "S here/paper",
                "O here/paper", "A here/paper", "M here/paper", "total here/paper", "charts (paper), setups");
    int ran = 0;
    for (const auto& row : kTableA1) {
        const std::filesystem::path file = std::filesystem::path(dataDir) / row.file;
        if (!std::filesystem::is_regular_file(file)) {
            std::printf("  %-11s (not found in %s)\n", row.file, dataDir.c_str());
            continue;
        }
        cam::PlanParams p;
        p.prepare.modelHeight = row.modelHeight;
        p.prepare.stockDiameter = row.stockDiameter;
        p.prepare.stockLength = row.stockLength;
        core::NullProgress progress;
        const cam::Plan plan = cam::runPlan(core::readMesh(file), p, progress);
        const auto& t = plan.timings;
        // M: the seed's phase M holds the detail recovery (timed inside runPlan) and the
        // fabrication sequence, timed here as `fresa plan --fabrication` runs it.
        const auto fabStart = std::chrono::steady_clock::now();
        const cam::Fabrication fab = cam::runFabrication(
            cam::jobPlanFrom(plan, p, cam::PlanSource{file.string(), ""}), cam::FabricationParams{}, progress);
        const double fabSeconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - fabStart).count();
        const double m = t.recovery + fabSeconds;
        const double a = t.association + t.boundarySmoothing;
        const double here = t.saliency + t.orientation + a + m;
        const double paper = row.s + row.o + row.a + row.m;
        auto cell = [](double h, double pp) {
            static char buf[5][64];
            static int k = 0;
            char* b = buf[k++ % 5];
            std::snprintf(b, 64, "%5.2f/%5.2f %4.0fx", h, pp, pp / std::max(h, 1e-6));
            return b;
        };
        std::printf("  %-11s %7zu | %s | %s | %s | %s | %6.2f/%6.2f %4.0fx | %zu (%d), %zu\n", row.file,
                    plan.prepared.filtered.faceCount(), cell(t.saliency, row.s), cell(t.orientation, row.o),
                    cell(a, row.a), cell(m, row.m), here, paper, paper / std::max(here, 1e-6),
                    plan.segmentation.charts.size(), row.charts, fab.setups.size());
        ++ran;
    }
    std::printf("  peak memory %ld MiB\n", peakRssMiB());
    return ran > 0 ? Success : BadInput;
}

} // namespace fresa::cli
