// Fresa — the plan's report.html and its offscreen pictures (saliency, segmentation, setups).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/plan_report.hpp"

#include "fresa/cam/verify.hpp"  // renderMesh, encodePng, Image
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"
#include "text_files.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace fresa::cam {
namespace {

using core::Vec3;

std::string fixed(double v, int decimals)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
    return buf;
}

std::string html(const std::string& s) { return detail::htmlEscape(s); }

/// Heat colours for a value in [0, 1]: dark blue, cyan, yellow, red (saliency, seed Fig. A.6).
Eigen::Vector3f heat(double t)
{
    t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0);
    const Eigen::Vector3f stops[4] = {{0.10f, 0.15f, 0.55f}, {0.15f, 0.75f, 0.85f}, {0.95f, 0.90f, 0.25f}, {0.85f, 0.12f, 0.10f}};
    const double s = t * 3;
    const int i = std::min(2, static_cast<int>(s));
    const auto f = static_cast<float>(s - i);
    return stops[i] * (1 - f) + stops[i + 1] * f;
}

Eigen::Vector3f rgb(const core::Rgba& c) { return {c.r / 255.0f, c.g / 255.0f, c.b / 255.0f}; }

/// `mesh` with its corners unshared, each coloured by its face: flat per-face colours in
/// renderMesh's per-vertex colouring.
std::pair<core::Mesh, std::vector<Eigen::Vector3f>> perFace(const core::Mesh& mesh, const std::vector<Eigen::Vector3f>& faceColour)
{
    core::Mesh out;
    std::vector<Eigen::Vector3f> colours;
    out.vertices.reserve(mesh.faceIndices.size());
    colours.reserve(mesh.faceIndices.size());
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        std::vector<core::Index> corners;
        for (std::size_t k = mesh.faceStart[f]; k < mesh.faceStart[f + 1]; ++k) {
            corners.push_back(static_cast<core::Index>(out.vertices.size()));
            out.vertices.push_back(mesh.vertices[mesh.faceIndices[k]]);
            colours.push_back(faceColour[f]);
        }
        out.addFace(corners);
    }
    return {std::move(out), std::move(colours)};
}

/// Views placed side by side in one picture.
struct Row {
    std::vector<Image> views;
    Image join() const
    {
        Image out;
        for (const Image& v : views) {
            out.width += v.width;
            out.height = std::max(out.height, v.height);
        }
        out.rgb.assign(static_cast<std::size_t>(out.width) * out.height * 3, 255);
        int x0 = 0;
        for (const Image& v : views) {
            for (int y = 0; y < v.height; ++y)
                std::copy_n(v.rgb.begin() + static_cast<std::ptrdiff_t>(y) * v.width * 3, v.width * 3,
                            out.rgb.begin() + (static_cast<std::ptrdiff_t>(y) * out.width + x0) * 3);
            x0 += v.width;
        }
        return out;
    }
};

/// Any unit vector orthogonal to `a`.
Vec3 orthogonal(const Vec3& a)
{
    const Vec3 t = std::abs(a.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
    return a.cross(t).normalized();
}

/// Four views round the axis (axis up), starting where the tool of side direction 0 comes
/// from; with `ends`, the two views along the axis as well.
Image aroundAxis(const Plan& plan, const core::Mesh& mesh, const std::vector<Eigen::Vector3f>& colours, bool ends, int size)
{
    const Vec3 axis = plan.visibility.axis.normalized();
    Vec3 first = plan.visibility.directions.empty() ? orthogonal(axis) : Vec3(-plan.visibility.directions.front());
    first = (first - first.dot(axis) * axis).normalized();
    if (!first.allFinite()) first = orthogonal(axis);
    const core::BoundingBox box = mesh.bounds();
    const Vec3 centre = box.centre();
    double radius = 0;
    for (const Vec3& p : mesh.vertices) radius = std::max(radius, (p - centre).norm());
    radius = std::max(radius * 1.05, 1e-3);
    Row row;
    for (int k = 0; k < 4; ++k) {
        const double t = k * 0.5 * 3.14159265358979323846;
        const Vec3 dir = std::cos(t) * first + std::sin(t) * axis.cross(first);
        row.views.push_back(renderMesh(mesh, colours, dir, axis, centre, radius, size));
    }
    if (ends) {
        row.views.push_back(renderMesh(mesh, colours, axis, first, centre, radius, size));
        row.views.push_back(renderMesh(mesh, colours, -axis, first, centre, radius, size));
    }
    return row.join();
}

/// A setup's stock and target in its frame: seen from the tool's side (+Z) and obliquely,
/// the rotation axis (X) up in the picture.
Image setupPicture(const PlanReportSetup& s, int size)
{
    const core::Mesh& frameMesh = s.stock.vertexCount() > 0 ? s.stock : s.target;
    const core::BoundingBox box = frameMesh.bounds();
    const Vec3 centre = box.valid() ? box.centre() : Vec3::Zero();
    double radius = 0;
    for (const Vec3& p : frameMesh.vertices) radius = std::max(radius, (p - centre).norm());
    radius = std::max(radius * 1.05, 1e-3);
    const Vec3 top = Vec3::UnitZ(), oblique = Vec3(0, -0.6, 1).normalized();
    const Eigen::Vector3f stockGrey(0.72f, 0.68f, 0.62f), targetColour(0.55f, 0.72f, 0.90f);
    Row row;
    for (const auto* m : {&s.stock, &s.target}) {
        if (m->faceCount() == 0) continue;
        const std::vector<Eigen::Vector3f> colours(m->vertexCount(), m == &s.stock ? stockGrey : targetColour);
        row.views.push_back(renderMesh(*m, colours, top, Vec3::UnitX(), centre, radius, size));
        row.views.push_back(renderMesh(*m, colours, oblique, Vec3::UnitX(), centre, radius, size));
    }
    return row.join();
}

std::string chartKind(const Plan& plan, const Chart& c)
{
    if (c.direction == static_cast<int>(plan.visibility.minusAxisIndex())) return "top";
    if (c.direction == static_cast<int>(plan.visibility.plusAxisIndex())) return "bottom";
    return "side";
}

} // namespace

void writePlanReport(const Plan& plan, const PlanParams& params, const PlanSource& source,
                     const std::vector<PlanReportSetup>& setups, const std::filesystem::path& dir,
                     const PlanReportOptions& options)
{
    if (options.imageSize < 16 || options.imageSize > 4096)
        throw core::UsageError("report image size must lie in [16, 4096] px, not " + std::to_string(options.imageSize));
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw core::OutputError(dir, ec.message());
    const core::Mesh& model = plan.prepared.model;
    const int size = options.imageSize;

    // Saliency per vertex (seed A.3.3), on the model with its detail.
    // The normalised values crowd near 0 on most models (a few features hold the peaks), so
    // the colours span [0, the 98th percentile]: the salient regions stand out.
    std::vector<double> sorted = plan.saliency.vertex;
    std::sort(sorted.begin(), sorted.end());
    const double top = sorted.empty() ? 1.0 : std::max(1e-9, sorted[static_cast<std::size_t>(0.98 * (sorted.size() - 1))]);
    std::vector<Eigen::Vector3f> saliency(model.vertexCount(), heat(0));
    for (std::size_t v = 0; v < saliency.size() && v < plan.saliency.vertex.size(); ++v)
        saliency[v] = heat(plan.saliency.vertex[v] / top);
    core::writeFileAtomically(dir / "saliency.png", encodePng(aroundAxis(plan, model, saliency, false, size)));

    // Segmentation: flat chart colours.
    std::vector<Eigen::Vector3f> faceColour(model.faceCount(), Eigen::Vector3f(0.5f, 0.5f, 0.5f));
    for (std::size_t f = 0; f < faceColour.size() && f < plan.segmentation.faceChart.size(); ++f)
        faceColour[f] = rgb(chartColor(plan.segmentation.faceChart[f]));
    const auto [flat, flatColours] = perFace(model, faceColour);
    core::writeFileAtomically(dir / "segmentation.png", encodePng(aroundAxis(plan, flat, flatColours, true, size)));

    for (std::size_t k = 0; k < setups.size(); ++k) {
        char name[32];
        std::snprintf(name, sizeof name, "setup-%02zu.png", k + 1);
        core::writeFileAtomically(dir / name, encodePng(setupPicture(setups[k], size / 2 + size / 4)));
    }

    const Segmentation& seg = plan.segmentation;
    const double surface = model.surfaceArea();
    const auto percent = [&](double area) { return fixed(surface > 0 ? 100 * area / surface : 0.0, 2); };
    const Vec3& a = plan.axis.axis;
    std::string o =
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Fresa plan</title>\n"
        "<style>body{font-family:sans-serif;margin:2em;max-width:75em;color:#222}"
        "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.25em .6em;text-align:left}"
        "th{background:#eee}td.n{text-align:right}.sw{display:inline-block;width:1.2em;height:.9em;border:1px solid #555}"
        "img{max-width:100%;border:1px solid #ccc}.warn{color:#9b2c2c}</style></head><body>\n<h1>Fabrication plan</h1>\n";
    o += "<table><tr><th>Model</th><td>" + html(source.file) + "</td></tr>";
    if (!source.sha256.empty()) o += "<tr><th>SHA-256</th><td><code>" + html(source.sha256) + "</code></td></tr>";
    o += "<tr><th>Model height</th><td>" + fixed(params.prepare.modelHeight, 2) + " mm (largest extent)</td></tr>";
    o += "<tr><th>Stock</th><td>cylinder &#216;" + fixed(params.prepare.stockDiameter, 2) + " x " +
         fixed(params.prepare.stockLength, 2) + " mm; the model needs &#216;" + fixed(plan.fit.diameterNeeded, 2) + " x " +
         fixed(plan.fit.lengthNeeded, 2) + " mm</td></tr>";
    o += "<tr><th>Rotation axis</th><td>(" + fixed(a.x(), 4) + ", " + fixed(a.y(), 4) + ", " + fixed(a.z(), 4) + ")" +
         (params.userAxis ? " (given)" : ", best of " + std::to_string(plan.axis.evaluated) + " candidates (seed A.3.2)") +
         "; score " + fixed(plan.axis.score, 1) + " mm&#178; (top " + fixed(plan.axis.aTop, 1) + ", bottom " +
         fixed(plan.axis.aBottom, 1) + ", side " + fixed(plan.axis.aSide, 1) + ")</td></tr>";
    o += "<tr><th>Surface</th><td>" + fixed(surface, 1) + " mm&#178;; " + std::to_string(model.faceCount()) +
         " faces</td></tr>";
    o += "<tr><th>Charts</th><td>" + std::to_string(seg.charts.size()) + " (seed: 6 to 8 on its models)</td></tr>";
    o += "<tr><th>Milled from a direction that does not see it</th><td>" + fixed(seg.nonVisibleArea, 2) + " mm&#178; (" +
         percent(seg.nonVisibleArea) + " %)</td></tr>";
    o += "<tr><th>Visible from no direction</th><td>" + fixed(plan.neverVisibleArea, 2) + " mm&#178; (" +
         percent(plan.neverVisibleArea) + " %, " + std::to_string(plan.neverVisibleFaces.size()) + " faces)</td></tr>";
    if (plan.recovery.restored.vertexCount() > 0) {
        const DetailRecoveryResult& rec = plan.recovery;
        o += "<tr><th>Fidelity (detail recovery, seed A.3.4)</th><td>mean " + fixed(rec.meanDistance * 100, 3) + " %, max " +
             fixed(rec.maxDistance * 100, 3) + " % of the bounding-box diagonal (filtered: mean " +
             fixed(rec.filteredMeanDistance * 100, 3) + " %, max " + fixed(rec.filteredMaxDistance * 100, 3) +
             " %; seed: under 1 % on average); " + std::to_string(rec.nonVisibleFaces.size()) + " faces (" +
             fixed(rec.nonVisibleArea, 2) + " mm&#178;) end up not visible from their chart's direction</td></tr>";
    }
    o += "</table>\n";
    for (const std::string& w : plan.warnings) o += "<p class=\"warn\">" + html(w) + "</p>\n";

    o += "<h2>Saliency</h2>\n<p>Multi-scale mesh saliency (seed A.3.3), blue low to red at the 98th percentile and "
         "above; four views round the rotation axis (the axis points up), the first from where setup A = 0 "
         "mills.</p>\n"
         "<img src=\"saliency.png\" alt=\"saliency\">\n";
    o += "<h2>Segmentation</h2>\n<p>The charts in their colours (as segmentation.ply): the same four views, then the "
         "two ends along the axis.</p>\n<img src=\"segmentation.png\" alt=\"segmentation\">\n";
    o += "<table><tr><th>Chart</th><th></th><th>Milled</th><th>A</th><th>Area</th><th>Faces</th></tr>\n";
    for (const Chart& c : seg.charts) {
        const core::Rgba col = chartColor(c.id);
        char hex[8];
        std::snprintf(hex, sizeof hex, "#%02x%02x%02x", col.r, col.g, col.b);
        const std::string kind = chartKind(plan, c);
        o += "<tr><td class=\"n\">" + std::to_string(c.id) + "</td><td><span class=\"sw\" style=\"background:" + hex +
             "\"></span></td><td>" + kind + "</td><td class=\"n\">" +
             (kind == "side" ? fixed(c.angleDeg, 1) + "&#176;" : std::string("&#8211;")) + "</td><td class=\"n\">" +
             fixed(c.area, 1) + " mm&#178;</td><td class=\"n\">" + std::to_string(c.faces.size()) + "</td></tr>\n";
    }
    o += "</table>\n";

    if (!setups.empty()) {
        o += "<h2>Setups</h2>\n<p>The fabrication sequence (seed A.3.5), in milling order. Each picture shows the setup's "
             "stock (brown) and target (blue) in the setup frame: first seen from the tool's side, then obliquely; "
             "the rotation axis points up.</p>\n";
        o += "<table><tr><th>#</th><th>Setup</th><th>A</th><th>Charts</th><th>Stock</th><th>Target</th><th>Removed</th>"
             "</tr>\n";
        for (std::size_t k = 0; k < setups.size(); ++k) {
            const PlanReportSetup& s = setups[k];
            std::string charts;
            for (int c : s.charts) charts += (charts.empty() ? "" : ", ") + std::to_string(c);
            const auto link = [](const std::string& file, const std::string& text) {
                return file.empty() ? text : "<a href=\"" + html(file) + "\">" + text + "</a>";
            };
            const bool side = s.name.rfind("side", 0) == 0;
            o += "<tr><td class=\"n\">" + std::to_string(k + 1) + "</td><td>" + html(s.name) + "</td><td class=\"n\">" +
                 (side ? fixed(s.aDeg, 1) + "&#176;" : std::string("&#8211;")) + "</td><td>" + charts + "</td><td class=\"n\">" +
                 link(s.stockFile, fixed(s.stockVolume, 0) + " mm&#179;") + "</td><td class=\"n\">" +
                 link(s.targetFile, fixed(s.targetVolume, 0) + " mm&#179;") + "</td><td class=\"n\">" +
                 fixed(s.stockVolume - s.targetVolume, 0) + " mm&#179;</td></tr>\n";
        }
        o += "</table>\n";
        for (std::size_t k = 0; k < setups.size(); ++k) {
            char name[32];
            std::snprintf(name, sizeof name, "setup-%02zu.png", k + 1);
            o += "<h3>" + std::to_string(k + 1) + ". " + html(setups[k].name) + "</h3>\n<img src=\"" + name + "\" alt=\"" +
                 html(setups[k].name) + "\">\n";
        }
    } else {
        o += "<p>No fabrication sequence in this plan (run <code>fresa plan --fabrication</code> for the setups' stock "
             "and target meshes).</p>\n";
    }
    o += "</body></html>\n";
    core::writeFileAtomically(dir / "report.html", o);
}

} // namespace fresa::cam
