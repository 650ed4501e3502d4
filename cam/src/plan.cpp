// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/plan.hpp"

#include "fresa/cam/hull.hpp"
#include "fresa/cam/ray_scene.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>

namespace fresa::cam {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Applies `fn(table, struct)` to every step's table and parameter struct, in pipeline order.
template <class PlanP, class Fn>
void forEachStep(PlanP& p, Fn&& fn)
{
    fn(prepareParamTable(), p.prepare);
    fn(saliencyParamTable(), p.saliency);
    fn(axisParamTable(), p.axis);
    fn(visibilityParamTable(), p.visibility);
    fn(segmentParamTable(), p.segment);
    fn(boundarySmoothingParamTable(), p.boundary);
    fn(detailRecoveryParamTable(), p.recovery);
}

double faceArea(const core::Mesh& m, std::size_t f) { return 0.5 * m.faceVectorArea(f).norm(); }

// Carries the plan's meshes and per-face / per-vertex results through plan.boundary's
// refinement (each new face takes its parent's values).
void refinePlan(Plan& plan)
{
    const MeshRefinement& r = plan.boundary.refinement;
    const std::size_t oldVertices = plan.prepared.filtered.vertexCount();
    plan.prepared.model = refineMesh(r, plan.prepared.model);
    plan.prepared.filtered = refineMesh(r, plan.prepared.filtered);
    const core::Mesh& mesh = plan.prepared.filtered;

    Visibility& vis = plan.visibility;
    const auto words = static_cast<std::size_t>(vis.words);
    std::vector<std::uint64_t> bits(r.faceCount() * words);
    for (std::size_t g = 0; g < r.faceCount(); ++g)
        std::copy_n(vis.bits.begin() + static_cast<std::ptrdiff_t>(r.faceParent[g] * words), words,
                    bits.begin() + static_cast<std::ptrdiff_t>(g * words));
    vis.bits = std::move(bits);
    vis.faces = r.faceCount();

    SaliencyResult& sal = plan.saliency;
    sal.face = refineFaceValues<double>(r, sal.face);
    if (sal.vertex.size() == oldVertices) sal.vertex = refineVertexValues(r, sal.vertex);
    if (sal.meanCurvature.size() == oldVertices) sal.meanCurvature = refineVertexValues(r, sal.meanCurvature);

    plan.axis.topFaces = refineFaceList(r, plan.axis.topFaces);
    plan.axis.bottomFaces = refineFaceList(r, plan.axis.bottomFaces);

    Segmentation& seg = plan.segmentation;
    seg.faceChart = plan.boundary.faceChart;
    seg.faceDirection.resize(r.faceCount());
    for (Chart& c : seg.charts) {
        c.faces.clear();
        c.area = 0;
    }
    seg.nonVisibleFaces.clear();
    seg.nonVisibleArea = 0;
    for (std::size_t g = 0; g < r.faceCount(); ++g) {
        Chart& c = seg.charts[static_cast<std::size_t>(seg.faceChart[g])];
        seg.faceDirection[g] = c.direction;
        c.faces.push_back(static_cast<std::uint32_t>(g));
        const double a = faceArea(mesh, g);
        c.area += a;
        if (!vis.visible(g, static_cast<std::size_t>(c.direction))) {
            seg.nonVisibleFaces.push_back(static_cast<std::uint32_t>(g));
            seg.nonVisibleArea += a;
        }
    }
}

nlohmann::ordered_json vec(const core::Vec3& v) { return nlohmann::ordered_json::array({v.x(), v.y(), v.z()}); }

} // namespace

std::map<std::string, std::string> planParameterValues(const PlanParams& params)
{
    std::map<std::string, std::string> out;
    forEachStep(params, [&](const auto& table, const auto& p) {
        for (const auto& [k, v] : table.values(p)) out[k] = v;
    });
    return out;
}

bool setPlanParameter(PlanParams& params, const std::string& name, const std::string& value)
{
    bool found = false;
    forEachStep(params, [&](const auto& table, auto& p) {
        if (!found && table.contains(name)) {
            table.set(p, name, value);
            found = true;
        }
    });
    return found;
}

std::vector<core::ParamInfo> planParameterInfos()
{
    std::vector<core::ParamInfo> out;
    const PlanParams defaults;
    forEachStep(defaults, [&](const auto& table, const auto&) {
        for (auto& i : table.infos()) out.push_back(std::move(i));
    });
    return out;
}

Plan runPlan(const core::Mesh& input, const PlanParams& params, core::Progress& progress)
{
    const auto start = Clock::now();
    Plan plan;

    auto t = Clock::now();
    {
        core::SubProgress sub(progress, 0.0, 0.15);
        plan.prepared = prepare(input, params.prepare, sub);
    }
    plan.timings.prepare = since(t);
    plan.warnings = plan.prepared.warnings;
    const core::Mesh& mesh = plan.prepared.filtered;
    const Stock stock = params.prepare.stock();

    // S: saliency (A.3.3), or the user's per-face values (the saliency brush's file).
    t = Clock::now();
    if (!params.saliencyFile.empty()) {
        plan.saliency.face = readFaceSaliency(params.saliencyFile, mesh.faceCount());
    } else {
        core::SubProgress sub(progress, 0.15, 0.35);
        plan.saliency = computeSaliency(mesh, params.saliency, sub);
    }
    plan.timings.saliency = since(t);

    // O: the rotation axis (A.3.2). Candidates whose rotated model does not fit the stock are
    // skipped; the fit depends only on extreme points, so it is tested on the convex hull.
    t = Clock::now();
    progress.report(0.35, "ray scene");
    const RayScene scene(mesh);
    const core::Mesh hull = convexHull(mesh);
    AxisParams axisParams = params.axis;
    axisParams.rays = params.visibility;
    axisParams.userAxis = params.userAxis;
    axisParams.fits = [&](const core::Vec3& d) { return fitOnAxis(hull, d, stock).fits; };
    {
        core::SubProgress sub(progress, 0.35, 0.6);
        plan.axis = findBestAxis(mesh, scene, axisParams, sub);
    }
    plan.fit = fitOnAxis(mesh, plan.axis.axis, stock);
    if (!plan.fit.fits) {
        // Only a user axis can get here (the search skips the directions that do not fit).
        throw core::InputError("the model does not fit the stock Ø" + core::formatNumber(stock.diameter) + " x " +
                               core::formatNumber(stock.length) + " mm along the given axis: it needs Ø" +
                               core::formatNumber(std::ceil(plan.fit.diameterNeeded * 10) / 10) + " x " +
                               core::formatNumber(std::ceil(plan.fit.lengthNeeded * 10) / 10) + " mm");
    }
    plan.timings.orientation = since(t);

    // A (first part): which faces each milling direction reaches (eq. A.4's visibility).
    t = Clock::now();
    {
        core::SubProgress sub(progress, 0.6, 0.75);
        plan.visibility = computeVisibility(mesh, scene, plan.axis.axis, params.visibility, sub);
    }
    {
        core::SubProgress sub(progress, 0.75, 0.88);
        plan.segmentation = segment(mesh, plan.visibility, plan.axis, plan.saliency.face, params.segment, sub);
    }
    plan.timings.association = since(t);

    // Boundary smoothing (A.3.3, Fig. A.8): split the faces along smoothed chart boundaries
    // and carry every per-face and per-vertex result to the refined mesh.
    t = Clock::now();
    if (params.boundary.enabled) {
        core::SubProgress sub(progress, 0.88, 0.92);
        plan.boundary = smoothBoundaries(mesh, plan.segmentation.faceChart,
                                         visibleChartRule(plan.segmentation, plan.visibility), params.boundary, sub);
        refinePlan(plan);
    }
    plan.timings.boundarySmoothing = since(t);
    t = Clock::now();
    std::vector<char> region(mesh.faceCount(), 2);
    for (auto f : plan.axis.topFaces) region[f] = 0;
    for (auto f : plan.axis.bottomFaces) region[f] = 1;
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const double a = faceArea(mesh, f);
        (region[f] == 0 ? plan.topArea : region[f] == 1 ? plan.bottomArea : plan.sideArea) += a;
        if (plan.visibility.visibleCount(f) == 0) {
            plan.neverVisibleFaces.push_back(static_cast<std::uint32_t>(f));
            plan.neverVisibleArea += a;
        }
    }
    if (!plan.neverVisibleFaces.empty()) {
        plan.warnings.push_back(std::to_string(plan.neverVisibleFaces.size()) +
                                " faces are visible from no milling direction (" +
                                core::formatNumber(std::round(plan.neverVisibleArea * 100) / 100) +
                                " mm^2): no cutter can reach them");
    }
    if (plan.segmentation.nonVisibleArea > plan.neverVisibleArea) {
        plan.warnings.push_back(core::formatNumber(std::round((plan.segmentation.nonVisibleArea - plan.neverVisibleArea) * 100) / 100) +
                                " mm^2 more are milled from a direction that does not see them (small charts merged "
                                "into their neighbours)");
    }
    plan.timings.association += since(t);

    // Detail recovery (A.3.4): the filtered model takes back the unfiltered differential
    // coordinates where its charts' directions still see every face (eq. A.6).
    t = Clock::now();
    if (params.recovery.enabled && params.prepare.taubinIterations > 0) {
        std::vector<core::Vec3> elevation(mesh.faceCount());
        for (std::size_t f = 0; f < mesh.faceCount(); ++f)
            elevation[f] = plan.visibility.elevation(static_cast<std::size_t>(plan.segmentation.faceDirection[f]));
        core::SubProgress sub(progress, 0.92, 1.0);
        plan.recovery = recoverDetail(plan.prepared.model, mesh, elevation, params.recovery, sub);
    }
    plan.timings.recovery = since(t);
    plan.timings.total = since(start);
    progress.report(1.0, "done");
    return plan;
}

std::string planJson(const Plan& plan, const PlanParams& params, const PlanSource& source)
{
    using J = nlohmann::ordered_json;
    const core::Mesh& mesh = plan.prepared.filtered;
    J j;
    j["format"] = "fresa-plan";
    j["version"] = 1;
    j["input"] = {{"file", source.file}, {"sha256", source.sha256}};
    J values = J::object();
    for (const auto& [k, v] : planParameterValues(params)) values[k] = v;
    j["parameters"] = values;
    j["user_axis"] = params.userAxis ? vec(*params.userAxis) : J();
    j["saliency_file"] = params.saliencyFile.empty() ? J() : J(params.saliencyFile.string());
    j["model"] = {{"vertices", mesh.vertexCount()},
                  {"faces", mesh.faceCount()},
                  {"scale", plan.prepared.scale},
                  {"translation_mm", vec(plan.prepared.translation)},
                  {"frame", "millimetres; the input scaled by 'scale' then moved by 'translation_mm', "
                            "centred on its bounding box"}};
    j["stock"] = {{"diameter_mm", params.prepare.stockDiameter},
                  {"length_mm", params.prepare.stockLength},
                  {"diameter_needed_mm", plan.fit.diameterNeeded},
                  {"length_needed_mm", plan.fit.lengthNeeded},
                  {"centre_mm", vec(plan.fit.centre)},
                  {"radial_margin_mm", plan.fit.radialMargin}};
    j["axis"] = {{"direction", vec(plan.axis.axis)},
                 {"source", params.userAxis ? "user" : "search"},
                 {"score_mm2", plan.axis.score},
                 {"a_top_mm2", plan.axis.aTop},
                 {"a_bottom_mm2", plan.axis.aBottom},
                 {"a_side_mm2", plan.axis.aSide},
                 {"candidates_evaluated", plan.axis.evaluated},
                 {"candidates_not_fitting_stock", plan.axis.skippedByStock}};
    j["regions"] = {{"top", {{"faces", plan.axis.topFaces.size()}, {"area_mm2", plan.topArea}}},
                    {"bottom", {{"faces", plan.axis.bottomFaces.size()}, {"area_mm2", plan.bottomArea}}},
                    {"side",
                     {{"faces", mesh.faceCount() - plan.axis.topFaces.size() - plan.axis.bottomFaces.size()},
                      {"area_mm2", plan.sideArea}}}};
    J directions = J::array();
    for (std::size_t k = 0; k < plan.visibility.directionCount(); ++k) {
        J d = {{"index", k}, {"travel", vec(plan.visibility.directions[k])}};
        d["a_deg"] = k < plan.visibility.sideCount() ? J(plan.visibility.angles[k]) : J();
        d["kind"] = k < plan.visibility.sideCount() ? "side" : (k == plan.visibility.plusAxisIndex() ? "+axis" : "-axis");
        directions.push_back(d);
    }
    j["milling_directions"] = directions;
    const Segmentation& seg = plan.segmentation;
    J charts = J::array();
    for (const Chart& c : seg.charts) {
        const bool side = c.direction < static_cast<int>(plan.visibility.sideCount());
        J jc = {{"id", c.id},
                {"kind", side ? "side" : (c.direction == static_cast<int>(plan.visibility.minusAxisIndex()) ? "top" : "bottom")},
                {"direction_index", c.direction},
                {"travel", vec(plan.visibility.directions[static_cast<std::size_t>(c.direction)])}};
        jc["a_deg"] = side ? J(c.angleDeg) : J();
        jc["area_mm2"] = c.area;
        jc["faces"] = c.faces.size();
        charts.push_back(jc);
    }
    j["charts"] = charts;
    j["segmentation"] = {{"energy", seg.energy}, {"sweeps", seg.sweeps}, {"expansions", seg.expansions}};
    // "never visible": no direction reaches the face; "milled unseen": the face's chart
    // direction does not see it (it includes the former, plus faces of merged charts).
    j["non_visible"] = {{"never_visible_faces", plan.neverVisibleFaces.size()},
                        {"never_visible_area_mm2", plan.neverVisibleArea},
                        {"milled_unseen_faces", seg.nonVisibleFaces.size()},
                        {"milled_unseen_area_mm2", seg.nonVisibleArea},
                        {"milled_unseen_share", seg.nonVisibleArea / std::max(mesh.surfaceArea(), 1e-300)}};
    const DetailRecoveryResult& rec = plan.recovery;
    const bool recovered = rec.restored.vertexCount() > 0;
    if (recovered) {
        // Fidelity (issue #3): vertex distances to the input, relative to its bbox diagonal.
        j["detail_recovery"] = {{"sweeps", rec.sweeps},
                                {"mean_distance_relative", rec.meanDistance},
                                {"max_distance_relative", rec.maxDistance},
                                {"filtered_mean_distance_relative", rec.filteredMeanDistance},
                                {"filtered_max_distance_relative", rec.filteredMaxDistance},
                                {"non_visible_faces", rec.nonVisibleFaces.size()},
                                {"non_visible_area_mm2", rec.nonVisibleArea}};
    } else {
        j["detail_recovery"] = J();
    }
    const BoundarySmoothingResult& bs = plan.boundary;
    const bool smoothed = bs.refinement.faceCount() > 0;
    if (smoothed) {
        j["boundary_smoothing"] = {{"faces_before", bs.refinement.sourceFaces},
                                   {"faces_after", bs.refinement.faceCount()},
                                   {"vertices_before", bs.refinement.sourceVertices},
                                   {"vertices_after", bs.refinement.vertexCount()},
                                   {"boundary_length_before_mm", bs.lengthBefore},
                                   {"boundary_length_after_mm", bs.lengthAfter},
                                   {"faces_kept_whole", bs.keptFaces}};
    } else {
        j["boundary_smoothing"] = J();
    }
    J done = J::array({"prepare", "saliency", "axis", "visibility", "segmentation"});
    J pending = J::array();
    if (smoothed) done.push_back("boundary smoothing");
    else pending.push_back("boundary smoothing");
    if (recovered) done.push_back("detail recovery");
    pending.push_back("fabrication sequence (fresa plan --fabrication)");
    j["steps_done"] = done;
    j["steps_pending"] = pending;
    j["warnings"] = plan.warnings;
    j["timings_file"] = "timings.json";
    return j.dump(2) + "\n";
}

std::string planTimingsJson(const Plan& plan)
{
    nlohmann::ordered_json j = {{"prepare_s", plan.timings.prepare},
                                {"saliency_s", plan.timings.saliency},
                                {"orientation_s", plan.timings.orientation},
                                {"association_s", plan.timings.association},
                                {"boundary_smoothing_s", plan.timings.boundarySmoothing},
                                {"recovery_s", plan.timings.recovery},
                                {"total_s", plan.timings.total}};
    return j.dump(2) + "\n";
}

core::Rgba chartColor(int id)
{
    // Hue in golden-angle steps, alternating two lightness levels: neighbouring ids differ.
    const double h = std::fmod(0.61803398874989485 * id + 0.08, 1.0) * 6.0;
    const double v = id % 2 ? 0.80 : 0.95, sat = id % 2 ? 0.65 : 0.50;
    const int i = static_cast<int>(h);
    const double f = h - i, p = v * (1 - sat), q = v * (1 - sat * f), t = v * (1 - sat * (1 - f));
    double r = v, g = t, b = p;
    switch (i % 6) {
    case 1: r = q; g = v; b = p; break;
    case 2: r = p; g = v; b = t; break;
    case 3: r = p; g = q; b = v; break;
    case 4: r = t; g = p; b = v; break;
    case 5: r = v; g = p; b = q; break;
    default: break;
    }
    auto c = [](double x) { return static_cast<std::uint8_t>(std::lround(std::clamp(x, 0.0, 1.0) * 255)); };
    return {c(r), c(g), c(b), 255};
}

core::Mesh segmentationMesh(const Plan& plan)
{
    core::Mesh m = plan.prepared.filtered;
    m.vertices = plan.prepared.model.vertices;  // same faces: show the unfiltered detail
    const std::size_t n = m.faceCount();
    m.faceAttr.label.assign(plan.segmentation.faceChart.begin(), plan.segmentation.faceChart.end());
    m.faceAttr.color.resize(n);
    for (std::size_t f = 0; f < n; ++f) m.faceAttr.color[f] = chartColor(m.faceAttr.label[f]);
    if (plan.saliency.face.size() == n) m.faceAttr.scalar = plan.saliency.face;
    return m;
}

void writePlan(const Plan& plan, const PlanParams& params, const PlanSource& source, const std::filesystem::path& dir)
{
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw core::OutputError(dir, ec.message());
    core::writeFileAtomically(dir / "plan.json", planJson(plan, params, source));
    core::writeFileAtomically(dir / "timings.json", planTimingsJson(plan));
    core::WriteOptions wo;
    wo.binary = true;
    core::writeMesh(segmentationMesh(plan), dir / "segmentation.ply", wo);
}

} // namespace fresa::cam
