// Fresa — reading a verification folder (verify.json, simulated.stl, deviation.ply) back into a VerifyResult.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The inverse of writeVerifyReport for what a viewer needs: the project file keeps a
// verification beside it (app/cli/project.hpp) and the app shows it again on open without
// simulating the job a second time. Every field is checked for its type; a missing or
// wrongly typed one names the file and the JSON path.
#include "fresa/cam/verify.hpp"

#include "fresa/core/io.hpp"
#include "text_files.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>

namespace fresa::cam {
namespace {

using Json = nlohmann::json;

class Reader {
public:
    explicit Reader(std::filesystem::path file) : file_(std::move(file)) {}

    const Json& at(const Json& j, const char* key, const std::string& where) const
    {
        if (!j.is_object() || !j.contains(key)) fail(where + key, "is missing");
        return j[key];
    }
    double number(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_number() || !std::isfinite(v.get<double>())) fail(where + key, "is not a finite number");
        return v.get<double>();
    }
    /// A number or null (the histogram's open ends).
    std::optional<double> numberOrNull(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (v.is_null()) return std::nullopt;
        return number(j, key, where);
    }
    std::size_t count(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0))
            fail(where + key, "is not a count");
        return v.get<std::size_t>();
    }
    int integer(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_number_integer()) fail(where + key, "is not a whole number");
        return v.get<int>();
    }
    std::string text(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_string()) fail(where + key, "is not text");
        return v.get<std::string>();
    }
    bool flag(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_boolean()) fail(where + key, "is not true or false");
        return v.get<bool>();
    }
    const Json& array(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_array()) fail(where + key, "is not a list");
        return v;
    }
    core::Vec3 vec(const Json& j, const char* key, const std::string& where) const
    {
        const Json& v = at(j, key, where);
        if (!v.is_array() || v.size() != 3) fail(where + key, "is not 3 numbers");
        core::Vec3 p;
        for (int i = 0; i < 3; ++i) {
            if (!v[i].is_number()) fail(where + key, "is not 3 numbers");
            p[i] = v[i].get<double>();
        }
        if (!p.allFinite()) fail(where + key, "is not finite");
        return p;
    }
    [[noreturn]] void fail(const std::string& where, const std::string& what) const
    {
        throw core::InputError(file_, "'" + where + "' " + what);
    }

private:
    std::filesystem::path file_;
};

VerifyFinding::Kind kindOf(const std::string& name, const Reader& rd, const std::string& where)
{
    for (int k = 0; k < 7; ++k)
        if (name == findingKindName(static_cast<VerifyFinding::Kind>(k))) return static_cast<VerifyFinding::Kind>(k);
    rd.fail(where, "is an unknown finding kind '" + name + "'");
}

} // namespace

VerifyReport readVerifyReport(const std::filesystem::path& dir)
{
    const auto file = dir / "verify.json";
    if (!std::filesystem::is_regular_file(file))
        throw core::InputError(dir, "not a verification folder: verify.json is missing (run `fresa verify JOB -o DIR`)");
    const Json j = detail::parseJson(detail::readText(file), file);
    const Reader rd(file);
    if (!j.is_object() || !j.contains("format") || j["format"] != "fresa-verify")
        throw core::InputError(file, "not a Fresa verification (\"format\" is not \"fresa-verify\")");
    const int version = rd.integer(j, "version", "");
    if (version > 1) throw core::InputError(file, "version " + std::to_string(version) + " was made by a newer Fresa");
    if (version < 1) rd.fail("version", "is not a known version");

    VerifyReport report;
    VerifyResult& r = report.result;
    r.passed = rd.flag(j, "passed", "");
    const Json& params = rd.at(j, "parameters", "");
    if (!params.is_object()) rd.fail("parameters", "is not an object");
    for (const auto& [name, value] : params.items()) {
        if (!value.is_string()) rd.fail("parameters." + name, "is not text");
        if (!verifyParamTable().contains(name)) continue;  // a parameter this Fresa no longer has
        try {
            verifyParamTable().set(report.params, name, value.get<std::string>());
        } catch (const core::Error& e) {
            rd.fail("parameters." + name, e.what());
        }
    }
    report.model = rd.text(j, "model", "");
    report.machine = rd.text(j, "machine", "");

    const Json& sim = rd.at(j, "simulation", "");
    r.moves = rd.count(sim, "moves", "simulation.");
    r.stockVolume = rd.number(sim, "stock_volume_mm3", "simulation.");
    r.finalVolume = rd.number(sim, "final_volume_mm3", "simulation.");
    r.memoryBytes = rd.count(sim, "dexel_memory_bytes", "simulation.");
    for (const Json& p : rd.array(j, "programs", "")) {
        VerifyProgramStats ps;
        ps.program = rd.text(p, "program", "programs[].");
        ps.moves = rd.count(p, "moves", "programs[].");
        ps.removedVolume = rd.number(p, "removed_volume_mm3", "programs[].");
        r.programs.push_back(std::move(ps));
    }

    const Json& dev = rd.at(j, "deviation", "");
    const std::string d = "deviation.";
    r.surfaceArea = rd.number(dev, "surface_area_mm2", d);
    r.withinArea = rd.number(dev, "within_tolerance_area_mm2", d);
    r.withinShare = rd.number(dev, "within_tolerance_percent", d);
    r.reachableWithinShare = rd.number(dev, "reachable_within_tolerance_percent", d);
    r.gougeArea = rd.number(dev, "gouge_area_mm2", d);
    r.leftoverArea = rd.number(dev, "leftover_area_mm2", d);
    r.declaredUnreachable = rd.number(dev, "declared_unreachable_area_mm2", d);
    r.maxGouge = rd.number(dev, "max_gouge_mm", d);
    r.maxGougeAt = rd.vec(dev, "max_gouge_at_mm", d);
    r.maxLeftover = rd.number(dev, "max_leftover_mm", d);
    // Since the per-face reach rule (older files: the area rule, the leftover all "real").
    if (dev.contains("reach_rule")) {
        const std::string rule = rd.text(dev, "reach_rule", d);
        if (rule != "faces" && rule != "area") rd.fail(d + "reach_rule", "is neither \"faces\" nor \"area\"");
        r.reachByFaces = rule == "faces";
        r.reachableArea = rd.number(dev, "reachable_area_mm2", d);
        r.reachableWithinArea = rd.number(dev, "reachable_within_tolerance_area_mm2", d);
        r.declaredLeftoverArea = rd.number(dev, "declared_leftover_area_mm2", d);
        r.realLeftoverArea = rd.number(dev, "real_leftover_area_mm2", d);
    } else {
        r.reachableArea = std::max(0.0, r.surfaceArea - r.declaredUnreachable);
        r.declaredLeftoverArea = std::min(r.leftoverArea, r.declaredUnreachable);
        r.realLeftoverArea = r.leftoverArea - r.declaredLeftoverArea;
    }
    const Json& hist = rd.array(dev, "histogram", d);
    for (std::size_t b = 0; b < hist.size(); ++b) {
        const std::string w = d + "histogram[" + std::to_string(b) + "].";
        const auto from = rd.numberOrNull(hist[b], "from_mm", w);
        const auto to = rd.numberOrNull(hist[b], "to_mm", w);
        // Bins between ascending edges with two open ends: the first opens below, the last above.
        if ((b == 0) != !from.has_value() || (b + 1 == hist.size()) != !to.has_value())
            rd.fail(w + "from_mm", "does not make bins with two open ends");
        if (to) {
            if (!r.histogramEdges.empty() && *to <= r.histogramEdges.back()) rd.fail(w + "to_mm", "is not ascending");
            r.histogramEdges.push_back(*to);
        }
        r.histogramArea.push_back(rd.number(hist[b], "area_mm2", w));
    }
    for (const Json& l : rd.array(dev, "leftover_by_setup", d)) {
        const std::string w = d + "leftover_by_setup[].";
        LeftoverRegion region;
        region.setup = rd.integer(l, "setup", w);
        region.name = rd.text(l, "name", w);
        region.area = rd.number(l, "area_mm2", w);
        region.declaredUnreachable = rd.number(l, "declared_unreachable_mm2", w);
        region.centroid = rd.vec(l, "centroid_mm", w);
        region.maxDeviation = rd.number(l, "max_deviation_mm", w);
        region.realArea = l.contains("real_area_mm2") ? rd.number(l, "real_area_mm2", w) : region.area;
        r.leftover.push_back(std::move(region));
    }

    const Json& counts = rd.at(j, "finding_counts", "");
    for (int k = 0; k < 7; ++k) {
        const char* name = findingKindName(static_cast<VerifyFinding::Kind>(k));
        r.findingCounts[static_cast<std::size_t>(k)] = rd.count(counts, name, "finding_counts.");
    }
    for (const Json& f : rd.array(j, "findings", "")) {
        const std::string w = "findings[].";
        VerifyFinding finding;
        finding.kind = kindOf(rd.text(f, "kind", w), rd, w + "kind");
        finding.setup = rd.integer(f, "setup", w);
        finding.program = rd.text(f, "program", w);
        finding.line = rd.integer(f, "line", w);
        finding.message = rd.text(f, "message", w);
        if (f.contains("volume_mm3")) finding.volume = rd.number(f, "volume_mm3", w);
        if (f.contains("where_mm")) {
            finding.where = rd.vec(f, "where_mm", w);
            finding.hasWhere = true;
        }
        r.findings.push_back(std::move(finding));
    }
    for (const Json& n : rd.array(j, "notes", "")) {
        if (!n.is_string()) rd.fail("notes[]", "is not text");
        r.notes.push_back(n.get<std::string>());
    }

    r.simulated = core::readMesh(dir / "simulated.stl");
    const auto deviationFile = dir / "deviation.ply";
    if (std::filesystem::exists(deviationFile)) {
        const core::Mesh m = core::readMesh(deviationFile);
        if (m.vertexAttr.scalar.size() != m.vertexCount())
            throw core::InputError(deviationFile, "has no per-vertex deviation (PLY vertex property 'scalar')");
        r.deviation = m.vertexAttr.scalar;
    }
    return report;
}

} // namespace fresa::cam
