// Fresa — the job folder: one program per setup, job.json and the setup sheet.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/job.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "text_files.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <regex>
#include <set>

namespace fresa::cam {

namespace {

double r3(double v) { return std::round(v * 1000.0) / 1000.0; }

nlohmann::ordered_json matrix(const Eigen::Matrix3d& m)
{
    nlohmann::ordered_json rows = nlohmann::ordered_json::array();
    for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
    return rows;
}

nlohmann::ordered_json vec(const core::Vec3& v) { return {v.x(), v.y(), v.z()}; }

std::string num(double v, int decimals)
{
    const double s = std::pow(10.0, decimals);
    return core::formatNumber(std::round(v * s) / s);
}

std::string duration(double seconds)
{
    const long s = std::lround(seconds);
    char buf[32];
    if (s >= 3600) std::snprintf(buf, sizeof buf, "%ld h %02ld min", s / 3600, (s / 60) % 60);
    else std::snprintf(buf, sizeof buf, "%ld min %02ld s", s / 60, s % 60);
    return buf;
}

std::string html(const std::string& text) { return detail::htmlEscape(text); }

const char* kindName(Setup::Kind k)
{
    switch (k) {
    case Setup::Kind::Side: return "side";
    case Setup::Kind::EndFirst: return "end-first";
    case Setup::Kind::Mold: return "mold";
    case Setup::Kind::EndSecond: return "end-second";
    }
    return "?";
}

std::string fileName(std::size_t index, const Setup& s, gcode::Dialect d)
{
    char buf[16];
    std::snprintf(buf, sizeof buf, "%02zu-", index + 1);
    return buf + s.name + std::string(gcode::fileExtension(d));
}

/// Top view (work XY) of a setup: the stock outline and the toolpaths, roughing blue and
/// finishing orange. Long paths are thinned to at most ~12000 points per operation.
std::string svgOf(const Setup& s, double stockLength, double stockRadius)
{
    const bool side = s.kind == Setup::Kind::Side;
    const double x0 = side ? -2 : -stockRadius - 6, x1 = side ? stockLength + 2 : stockRadius + 6;
    const double y0 = -stockRadius - 6, y1 = stockRadius + 6;
    const double scale = 560.0 / std::max(x1 - x0, y1 - y0);
    const double w = (x1 - x0) * scale, h = (y1 - y0) * scale;
    auto X = [&](double x) { return num((x - x0) * scale, 1); };
    auto Y = [&](double y) { return num((y1 - y) * scale, 1); };  // +Y up
    std::string out = "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" + num(w, 0) + "\" height=\"" + num(h, 0) +
                      "\" viewBox=\"0 0 " + num(w, 0) + " " + num(h, 0) + "\">\n";
    out += "<rect width=\"100%\" height=\"100%\" fill=\"#fbfbf8\"/>\n";
    if (side) {
        out += "<rect x=\"" + X(0) + "\" y=\"" + Y(stockRadius) + "\" width=\"" + num(stockLength * scale, 1) + "\" height=\"" +
               num(2 * stockRadius * scale, 1) + "\" fill=\"#e8e2d6\" stroke=\"#8a7f6a\"/>\n";
    } else if (s.kind == Setup::Kind::Mold) {  // the block, as wide as the stock plus the cutter
        out += "<rect x=\"" + X(-stockRadius - 5) + "\" y=\"" + Y(stockRadius + 5) + "\" width=\"" +
               num((2 * stockRadius + 10) * scale, 1) + "\" height=\"" + num((2 * stockRadius + 10) * scale, 1) +
               "\" fill=\"#e8e2d6\" stroke=\"#8a7f6a\"/>\n";
    } else {
        out += "<circle cx=\"" + X(0) + "\" cy=\"" + Y(0) + "\" r=\"" + num(stockRadius * scale, 1) +
               "\" fill=\"#e8e2d6\" stroke=\"#8a7f6a\"/>\n";
    }
    const char* colours[] = {"#2b6cb0", "#dd6b20", "#2f855a", "#9b2c2c"};
    for (std::size_t k = 0; k < s.operations.size(); ++k) {
        const auto& moves = s.operations[k].path.moves;
        if (moves.empty()) continue;
        // Faithful at the picture's scale: a point is drawn when it is 0.75 px or more from
        // the last one drawn (and always before a rapid), so the path keeps its shape.
        std::string d;
        bool pen = false;
        double lx = 0, ly = 0;
        const double minStep = 0.75 / scale;
        for (std::size_t i = 0; i < moves.size(); ++i) {
            const auto& m = moves[i];
            if (m.kind == MoveKind::Rapid) {
                pen = false;
                continue;
            }
            // Moves that turn A (rotary finishing) are drawn where they touch the part as it
            // stands at A = 0, seen from above: the half facing up; the far half is hidden.
            core::Vec3 at = m.to;
            if (std::isfinite(m.a)) {
                const double t = -m.a * std::numbers::pi / 180.0;
                at = {m.to.x(), std::cos(t) * m.to.y() - std::sin(t) * m.to.z(),
                      std::sin(t) * m.to.y() + std::cos(t) * m.to.z()};
                if (at.z() < 0) {
                    pen = false;
                    continue;
                }
            }
            const bool last = i + 1 == moves.size() || moves[i + 1].kind == MoveKind::Rapid;
            if (pen && !last && std::hypot(at.x() - lx, at.y() - ly) < minStep) continue;
            d += pen ? 'L' : 'M';
            d += X(at.x());
            d += ' ';
            d += Y(at.y());
            lx = at.x();
            ly = at.y();
            pen = true;
        }
        out += "<path d=\"" + d + "\" fill=\"none\" stroke=\"" + colours[k % 4] +
               "\" stroke-width=\"0.6\" stroke-opacity=\"0.75\"/>\n";
    }
    out += "</svg>\n";
    return out;
}

} // namespace

std::string formatFaceRanges(const std::vector<std::uint32_t>& faces)
{
    std::string out;
    for (std::size_t i = 0; i < faces.size();) {
        std::size_t k = i;
        while (k + 1 < faces.size() && faces[k + 1] == faces[k] + 1) ++k;
        if (!out.empty()) out += ',';
        out += std::to_string(faces[i]);
        if (k > i) out += '-' + std::to_string(faces[k]);
        i = k + 1;
    }
    return out;
}

std::optional<std::vector<std::uint32_t>> parseFaceRanges(const std::string& text, std::size_t faceCount, std::string* error)
{
    std::vector<std::uint32_t> faces;
    std::size_t pos = 0;
    auto fail = [&](const std::string& what) -> std::optional<std::vector<std::uint32_t>> {
        if (error) *error = what + " at character " + std::to_string(pos + 1);
        return std::nullopt;
    };
    auto number = [&](std::uint64_t& v) {
        const std::size_t start = pos;
        v = 0;
        while (pos < text.size() && text[pos] >= '0' && text[pos] <= '9' && pos - start < 12) v = v * 10 + unsigned(text[pos++] - '0');
        return pos > start;
    };
    while (pos < text.size()) {
        std::uint64_t first = 0, last = 0;
        if (!number(first)) return fail("expected a face index");
        last = first;
        if (pos < text.size() && text[pos] == '-') {
            ++pos;
            if (!number(last)) return fail("expected the last face index of a range");
        }
        if (last < first) return fail("range " + std::to_string(first) + "-" + std::to_string(last) + " runs backwards");
        if (last >= faceCount)
            return fail("face " + std::to_string(last) + " is beyond the model's " + std::to_string(faceCount) + " faces");
        if (!faces.empty() && first <= faces.back()) return fail("face " + std::to_string(first) + " is not ascending");
        for (std::uint64_t f = first; f <= last; ++f) faces.push_back(static_cast<std::uint32_t>(f));
        if (pos < text.size()) {
            if (text[pos] != ',') return fail("expected ','");
            ++pos;
            if (pos == text.size()) return fail("expected a face index after ','");
        }
    }
    return faces;
}

std::string jobJson(const Job& job, const JobPlan& plan, const JobParams& params, gcode::Dialect dialect,
                    const std::vector<std::string>& programFiles)
{
    nlohmann::ordered_json j;
    j["format"] = "fresa-job";
    j["version"] = 1;
    j["plan"] = {{"model", plan.source}, {"model_sha256", plan.sourceSha256}, {"plan_sha256", plan.planSha256}};
    j["machine"] = job.machine;
    j["material"] = job.material;
    j["post"] = std::string(gcode::dialectName(dialect));
    j["plan_dir"] = plan.planDir;
    j["stock"] = {{"diameter_mm", plan.stock.diameter}, {"length_mm", plan.stock.length}};
    // p_s = rotation (p - centre) + offset: the plan's model (segmentation.ply) in the
    // stock frame (axis +X, Y = Z = 0 on it, x in [0, length]).
    j["model_to_stock"] = {{"rotation", matrix(job.modelToStock)},
                           {"centre_mm", vec(job.modelCentre)},
                           {"offset_mm", vec(core::Vec3(plan.stock.length / 2, 0, 0))}};
    nlohmann::ordered_json p = nlohmann::ordered_json::object();
    for (const auto& [k, v] : jobParameterValues(params)) p[k] = v;
    j["parameters"] = p;
    std::set<int> toolIds;
    nlohmann::ordered_json tools = nlohmann::ordered_json::array();
    nlohmann::ordered_json setups = nlohmann::ordered_json::array();
    for (std::size_t i = 0; i < job.setups.size(); ++i) {
        const Setup& s = job.setups[i];
        nlohmann::ordered_json ops = nlohmann::ordered_json::array();
        for (const auto& op : s.operations) {
            if (toolIds.insert(op.tool.id).second)
                tools.push_back({{"id", op.tool.id}, {"name", op.tool.name}, {"type", machine::toolTypeName(op.tool.type)},
                                 {"diameter_mm", op.tool.diameter}, {"corner_radius_mm", op.tool.cornerRadius},
                                 {"flute_length_mm", op.tool.fluteLength}, {"stickout_mm", op.tool.stickout},
                                 {"shank_diameter_mm", op.tool.shankDiameter}, {"holder_diameter_mm", op.tool.holderDiameter},
                                 {"holder_length_mm", op.tool.holderLength}});
            ops.push_back({{"name", op.name},
                           {"tool", op.tool.id},
                           {"rpm", r3(op.rpm)},
                           {"feed_mm_min", r3(op.feed)},
                           {"plunge_feed_mm_min", r3(op.plungeFeed)},
                           {"stepover_mm", r3(op.stepover)},
                           {"moves", op.path.moves.size()},
                           {"cut_length_mm", r3(op.path.length(MoveKind::Cut))},
                           {"ramp_length_mm", r3(op.path.length(MoveKind::Ramp))},
                           {"link_length_mm", r3(op.path.length(MoveKind::Link))},
                           {"rapid_length_mm", r3(op.path.length(MoveKind::Rapid))}});
        }
        nlohmann::ordered_json sj;
        sj["index"] = i + 1;
        sj["name"] = s.name;
        sj["file"] = i < programFiles.size() ? programFiles[i] : "";
        sj["kind"] = kindName(s.kind);
        sj["title"] = s.title;
        if (s.kind == Setup::Kind::Side) sj["a_deg"] = r3(s.aDeg);
        else sj["a_deg"] = nullptr;
        sj["charts"] = s.charts;
        // Work coordinates of the program: p_w = rotation p_s + offset (for side setups
        // rotation = Rx(a_deg); the program's A axis turns the stock by its A word on top).
        sj["frame"] = {{"rotation", matrix(s.frame.rotation)}, {"offset_mm", vec(s.frame.offset)}};
        sj["operations"] = ops;
        sj["estimated_seconds"] = r3(s.estimatedSeconds);
        sj["unreachable_area_mm2"] = r3(s.unreachableArea);
        sj["mounting"] = s.mounting;
        sj["warnings"] = s.warnings;
        setups.push_back(sj);
    }
    j["tools"] = tools;
    j["setups"] = setups;
    j["estimated_seconds"] = r3(job.estimatedSeconds);
    j["unreachable_area_mm2"] = r3(job.unreachableArea);
    // The faces behind that area (plan model's face indices, segmentation.ply order):
    // `fresa verify` leaves them out of the reachable surface (verify.hpp).
    j["unreachable_faces"] = {{"face_count", plan.model.faceCount()}, {"ranges", formatFaceRanges(job.unreachableFaces)}};
    j["drop_cutter_samples"] = job.dropSamples;
    j["warnings"] = job.warnings;
    return j.dump(2) + "\n";
}

namespace {

std::string setupSheet(const Job& job, const JobPlan& plan, gcode::Dialect dialect, const std::vector<std::string>& files)
{
    std::string o = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Fresa setup sheet</title>\n"
                    "<style>body{font-family:sans-serif;margin:2em;max-width:60em;color:#222}"
                    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.25em .6em;text-align:left}"
                    "th{background:#eee}.warn{color:#9b2c2c}section{border-top:2px solid #444;margin-top:2em}"
                    "@media print{section{page-break-before:always}}</style></head><body>\n";
    o += "<h1>Setup sheet</h1>\n<table>";
    o += "<tr><th>Model</th><td>" + html(plan.source) + "</td></tr>";
    o += "<tr><th>Machine</th><td>" + html(job.machine) + " (" + std::string(gcode::dialectName(dialect)) + ")</td></tr>";
    o += "<tr><th>Stock</th><td>cylinder &#216;" + num(plan.stock.diameter, 1) + " x " + num(plan.stock.length, 1) + " mm, " +
         html(job.material) + "</td></tr>";
    o += "<tr><th>Programs</th><td>" + std::to_string(job.setups.size()) + "</td></tr>";
    o += "<tr><th>Total estimated time</th><td><b>" + duration(job.estimatedSeconds) +
         "</b> of machining (plus tool changes and mounting)</td></tr></table>\n";
    if (!job.warnings.empty()) {
        o += "<h2>Warnings</h2><ul>";
        for (const auto& w : job.warnings) o += "<li class=\"warn\">" + html(w) + "</li>";
        o += "</ul>\n";
    }
    o += "<h2>Tools</h2><table><tr><th>T</th><th>Tool</th><th>&#216; mm</th><th>Flute mm</th><th>Stick-out mm</th></tr>";
    std::set<int> seen;
    for (const auto& s : job.setups)
        for (const auto& op : s.operations)
            if (seen.insert(op.tool.id).second)
                o += "<tr><td>T" + std::to_string(op.tool.id) + "</td><td>" + html(op.tool.name) + "</td><td>" +
                     num(op.tool.diameter, 3) + "</td><td>" + num(op.tool.fluteLength, 1) + "</td><td>" +
                     num(op.tool.stickout, 1) + "</td></tr>";
    o += "</table>\n";
    for (std::size_t i = 0; i < job.setups.size(); ++i) {
        const Setup& s = job.setups[i];
        o += "<section><h2>" + std::to_string(i + 1) + ". " + html(files[i]) + "</h2>\n<p>" + html(s.title) + "</p>\n";
        o += "<p>Estimated time: <b>" + duration(s.estimatedSeconds) + "</b></p>\n<h3>Mounting and zero</h3><ol>";
        for (const auto& m : s.mounting) o += "<li>" + html(m) + "</li>";
        o += "</ol>\n<h3>Operations</h3><table><tr><th>Operation</th><th>Tool</th><th>rpm</th><th>Feed mm/min</th>"
             "<th>Stepover mm</th><th>Cut length mm</th></tr>";
        for (const auto& op : s.operations)
            o += "<tr><td>" + html(op.name) + "</td><td>T" + std::to_string(op.tool.id) + "</td><td>" +
                 num(op.rpm, 0) + "</td><td>" + num(op.feed, 0) + "</td><td>" + num(op.stepover, 3) + "</td><td>" +
                 num(op.path.length(MoveKind::Cut), 0) + "</td></tr>";
        o += "</table>\n<h3>Toolpaths (top view, work coordinates)</h3>\n" +
             svgOf(s, plan.stock.length, plan.stock.diameter / 2);
        if (s.unreachableArea > 0)
            o += "<p class=\"warn\">" + num(s.unreachableArea, 2) + " mm&#178; of this setup's surface cannot be touched by the finishing cutter.</p>\n";
        for (const auto& w : s.warnings) o += "<p class=\"warn\">" + html(w) + "</p>\n";
        o += "</section>\n";
    }
    o += "</body></html>\n";
    return o;
}

} // namespace

void writeJob(const Job& job, const JobPlan& plan, const JobParams& params, gcode::Dialect dialect,
              const machine::MachineProfile& machine, const std::filesystem::path& dir)
{
    if (dialect == gcode::Dialect::Grbl)
        for (const auto& s : job.setups)
            if (s.kind == Setup::Kind::Side)
                throw core::InputError("GRBL 1.1 drives 3 axes only: the side setups need the A axis (use --post grblhal, "
                                       "uccnc or linuxcnc, or --end-setups only for a 3-axis machine)");
    // Post everything first: nothing is written when one program cannot be.
    std::vector<std::string> files, texts;
    const gcode::PostOptions options = postOptionsFor(machine, dialect);
    for (std::size_t i = 0; i < job.setups.size(); ++i) {
        files.push_back(fileName(i, job.setups[i], dialect));
        gcode::PostOptions o = options;
        o.programName = files.back();
        texts.push_back(gcode::post(job.setups[i].program, dialect, o));
    }
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw core::OutputError(dir, ec.message());
    for (std::size_t i = 0; i < files.size(); ++i) core::writeFileAtomically(dir / files[i], texts[i]);
    core::writeFileAtomically(dir / "job.json", jobJson(job, plan, params, dialect, files));
    core::writeFileAtomically(dir / "setup-sheet.html", setupSheet(job, plan, dialect, files));
    // Programs of an earlier job in this folder would be run by mistake: remove them.
    const std::regex stale(R"(\d\d-.+\.(tap|nc|ngc))");
    const std::set<std::string> keep(files.begin(), files.end());
    for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
        const std::string name = entry.path().filename().string();
        if (entry.is_regular_file() && std::regex_match(name, stale) && !keep.count(name))
            std::filesystem::remove(entry.path(), ec);
    }
}

} // namespace fresa::cam
