// Fresa — job verification: read the job folder, simulate its programs on one tri-dexel stock, compare, report.
// See fresa/cam/verify.hpp for the frames, the checks and the pass rule.
//
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/verify.hpp"

#include "fresa/cam/job.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"
#include "fresa/gcode/interpreter.hpp"

#include "text_files.hpp"

#include <nlohmann/json.hpp>
#include <png.h>
#include <tbb/parallel_for.h>

#include <csetjmp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>

#include "frame_text.hpp"

namespace fresa::cam {

using core::Vec3;

const core::ParamTable<VerifyParams>& verifyParamTable()
{
    static const core::ParamTable<VerifyParams> table{
        {"resolution", &VerifyParams::resolution, "mm", 0.005, 5.0,
         "tri-dexel ray spacing of the simulated stock (issue 5: 0.05 mm for a 72 mm stock)"},
        {"tolerance", &VerifyParams::tolerance, "mm", 1e-4, 10.0, "deviation counted as within tolerance (+-)"},
        {"max-gouge", &VerifyParams::maxGouge, "mm", 0.0, 10.0, "deepest gouge (material removed inside the model) that passes"},
        {"min-within", &VerifyParams::minWithinShare, "%", 0.0, 100.0,
         "share of the reachable surface that must be within tolerance"},
        {"chord-tolerance", &VerifyParams::chordTolerance, "mm", 1e-4, 1.0, "helix chord error of A moves and arcs"},
        {"search-distance", &VerifyParams::searchDistance, "mm", 0.01, 100.0,
         "deviation search along the normal each way (larger deviations are clamped)"},
        {"crash-volume", &VerifyParams::crashVolume, "mm^3", 0.0, 1e6,
         "material met by a rapid, shank or holder that counts as a crash"},
        {"collision-spacing", &VerifyParams::collisionSpacing, "mm", 0.0, 5.0,
         "ray sampling of the shank check (0: every ray)"},
        {"holder-spacing", &VerifyParams::holderSpacing, "mm", 0.0, 10.0,
         "ray sampling of the holder check (0: every ray; contacts narrower than this may pass)"},
        {"park-height", &VerifyParams::parkHeight, "mm", 0.0, 1000.0, "each program starts this far above the stock"},
        {"mesh-cell", &VerifyParams::meshCell, "mm", 0.005, 10.0, "cell of simulated.stl (at least the resolution)"},
        {"image-size", &VerifyParams::imageSize, "px", 16, 4096, "side of each view in the report pictures"},
        {"remeasure-gouges", &VerifyParams::remeasureGouges, "", 0, 100000,
         "gouge readings up to 1.5 resolution past max-gouge re-measured on local stocks ten times finer (the deepest first; 0: none)"},
    };
    return table;
}

const char* findingKindName(VerifyFinding::Kind kind)
{
    switch (kind) {
    case VerifyFinding::Kind::RapidThroughMaterial: return "rapid-through-material";
    case VerifyFinding::Kind::CutAboveFlutes: return "cut-above-flutes";
    case VerifyFinding::Kind::HolderContact: return "holder-contact";
    case VerifyFinding::Kind::OutsideTravel: return "outside-travel";
    case VerifyFinding::Kind::ALimit: return "a-outside-limits";
    case VerifyFinding::Kind::SpindleOff: return "spindle-off-while-cutting";
    case VerifyFinding::Kind::ProgramError: return "program-error";
    }
    return "?";
}

namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::size_t kMaxFindingsPerKind = 100;  ///< per program: the rest are only counted

Vec3 rotateX(const Vec3& p, double deg)
{
    const double a = deg * kPi / 180.0, c = std::cos(a), s = std::sin(a);
    return {p.x(), c * p.y() - s * p.z(), s * p.y() + c * p.z()};
}

// ---------------------------------------------------------------------------------------
// job.json

Eigen::Matrix3d matrixOf(const nlohmann::json& j, const std::filesystem::path& file, const std::string& where)
{
    Eigen::Matrix3d m;
    if (!j.is_array() || j.size() != 3) throw core::InputError(file, where + ": expected 3 rows of 3 numbers");
    for (int r = 0; r < 3; ++r) {
        if (!j[r].is_array() || j[r].size() != 3) throw core::InputError(file, where + ": expected 3 rows of 3 numbers");
        for (int c = 0; c < 3; ++c) m(r, c) = j[r][c].get<double>();
    }
    if (!m.allFinite() || (m * m.transpose() - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-6 ||
        m.determinant() < 0)
        throw core::InputError(file, where + ": not a rotation matrix");
    return m;
}

Vec3 vecOf(const nlohmann::json& j, const std::filesystem::path& file, const std::string& where)
{
    if (!j.is_array() || j.size() != 3) throw core::InputError(file, where + ": expected 3 numbers");
    const Vec3 v(j[0].get<double>(), j[1].get<double>(), j[2].get<double>());
    if (!v.allFinite()) throw core::InputError(file, where + ": not finite");
    return v;
}

} // namespace

VerifyInput readVerifyInput(const std::filesystem::path& jobDir, const std::filesystem::path& modelFile,
                            const std::filesystem::path& resourcesDir)
{
    const auto jobFile = jobDir / "job.json";
    if (!std::filesystem::is_regular_file(jobFile))
        throw core::InputError(jobDir, "not a job folder: job.json is missing (run `fresa job MODEL -o DIR` first)");
    const std::string text = detail::readText(jobFile);
    const nlohmann::json j = detail::parseJson(text, jobFile);
    VerifyInput in;
    Eigen::Matrix3d R;
    Vec3 centre, offset;
    std::string planDir;
    try {
        if (j.value("format", "") != "fresa-job") throw core::InputError(jobFile, "format is not \"fresa-job\"");
        in.stockDiameter = j.at("stock").at("diameter_mm").get<double>();
        in.stockLength = j.at("stock").at("length_mm").get<double>();
        if (!(in.stockDiameter > 0) || !(in.stockLength > 0) || !std::isfinite(in.stockDiameter) ||
            !std::isfinite(in.stockLength))
            throw core::InputError(jobFile, "stock: diameter_mm and length_mm must be > 0");
        const auto& ms = j.at("model_to_stock");
        R = matrixOf(ms.at("rotation"), jobFile, "model_to_stock.rotation");
        centre = vecOf(ms.at("centre_mm"), jobFile, "model_to_stock.centre_mm");
        offset = vecOf(ms.at("offset_mm"), jobFile, "model_to_stock.offset_mm");
        planDir = j.value("plan_dir", "");
        in.machineName = j.value("machine", "");
        for (const auto& t : j.at("tools")) {
            VerifyTool tool;
            tool.id = t.at("id").get<int>();
            tool.name = t.value("name", "");
            const std::string type = t.at("type").get<std::string>();
            const std::string where = "tools: T" + std::to_string(tool.id);
            if (type == "flat") tool.cutter.shape = CutterShape::Flat;
            else if (type == "ball") tool.cutter.shape = CutterShape::Ball;
            else if (type == "bull") tool.cutter.shape = CutterShape::Bull;
            else throw core::InputError(jobFile, where + ": unknown type \"" + type + "\" (flat, ball or bull)");
            tool.cutter.diameter = t.at("diameter_mm").get<double>();
            tool.cutter.cornerRadius = t.value("corner_radius_mm", 0.0);
            if (tool.cutter.shape == CutterShape::Ball) tool.cutter.cornerRadius = tool.cutter.diameter / 2;
            tool.cutter.fluteLength = t.at("flute_length_mm").get<double>();
            tool.cutter.shankDiameter = t.at("shank_diameter_mm").get<double>();
            tool.stickout = t.at("stickout_mm").get<double>();
            tool.holderDiameter = t.value("holder_diameter_mm", 0.0);
            tool.holderLength = t.value("holder_length_mm", 0.0);
            const auto& c = tool.cutter;
            const bool ok = std::isfinite(c.diameter) && c.diameter > 0 && std::isfinite(c.fluteLength) &&
                            c.fluteLength >= (c.shape == CutterShape::Flat ? 0.0 : c.shape == CutterShape::Ball
                                                                                         ? c.diameter / 2
                                                                                         : c.cornerRadius) &&
                            c.fluteLength > 0 && c.shankDiameter > 0 && std::isfinite(tool.stickout) &&
                            tool.stickout >= c.fluteLength && tool.holderDiameter >= 0 && tool.holderLength >= 0 &&
                            (c.shape != CutterShape::Bull || (c.cornerRadius > 0 && c.cornerRadius <= c.diameter / 2));
            if (!ok)
                throw core::InputError(jobFile, where + ": inconsistent sizes (diameter > 0, flute length >= the "
                                                        "corner radius, stick-out >= flute length, shank > 0)");
            in.tools.push_back(tool);
        }
        // The job's own total (faces no setup reaches); the per-setup figures overlap where
        // an end setup finishes side faces.
        in.declaredUnreachable = j.value("unreachable_area_mm2", -1.0);
        // Which faces (jobs written before this field lack it: the area rule then).
        if (j.contains("unreachable_faces")) {
            const auto& uf = j.at("unreachable_faces");
            in.unreachableFacesOf = uf.at("face_count").get<std::size_t>();
            std::string error;
            auto faces = parseFaceRanges(uf.at("ranges").get<std::string>(), in.unreachableFacesOf, &error);
            if (!faces) throw core::InputError(jobFile, "unreachable_faces.ranges: " + error);
            in.unreachableFaces = std::move(*faces);
            in.hasUnreachableFaces = true;
        }
        for (const auto& sj : j.at("setups")) {
            VerifySetup s;
            s.index = sj.at("index").get<int>();
            s.name = sj.at("name").get<std::string>();
            s.file = sj.at("file").get<std::string>();
            const std::string where = "setups[" + std::to_string(s.index) + "]";
            const std::string kind = sj.at("kind").get<std::string>();
            // The mold is cut from its own block, not from the stock (job.hpp).
            if (kind == "mold") continue;
            if (kind == "side") s.kind = VerifySetup::Kind::Side;
            else if (kind == "end-first") s.kind = VerifySetup::Kind::EndFirst;
            else if (kind == "end-second") s.kind = VerifySetup::Kind::EndSecond;
            else throw core::InputError(jobFile, where + ".kind: \"" + kind + "\" is not side, end-first or end-second");
            if (s.kind == VerifySetup::Kind::Side) s.aDeg = sj.at("a_deg").get<double>();
            s.rotation = matrixOf(sj.at("frame").at("rotation"), jobFile, where + ".frame.rotation");
            s.offset = vecOf(sj.at("frame").at("offset_mm"), jobFile, where + ".frame.offset_mm");
            if (sj.contains("charts")) s.charts = sj.at("charts").get<std::vector<int>>();
            s.unreachableArea = sj.value("unreachable_area_mm2", 0.0);
            if (s.file.empty() || s.file.find('/') != std::string::npos || s.file.find('\\') != std::string::npos)
                throw core::InputError(jobFile, where + ".file: \"" + s.file + "\" is not a file name in the job folder");
            in.setups.push_back(std::move(s));
        }
    } catch (const nlohmann::json::exception& e) {
        throw core::InputError(jobFile, std::string("missing or mistyped field: ") + e.what());
    }
    if (in.setups.empty()) throw core::InputError(jobFile, "setups: the job has no setup");
    for (auto& s : in.setups) {
        const auto file = jobDir / s.file;
        if (!std::filesystem::is_regular_file(file))
            throw core::InputError(jobFile, "setup " + std::to_string(s.index) + ": program " + s.file + " is missing");
        s.program = gcode::parseFile(file);
        s.program.name = s.file;
    }

    std::filesystem::path model = modelFile;
    if (model.empty()) {
        if (planDir.empty())
            throw core::InputError(jobFile, "plan_dir is empty: give the model with --model");
        std::filesystem::path pd(planDir);
        if (pd.is_relative()) pd = jobDir / pd;
        model = pd / "segmentation.ply";
        if (!std::filesystem::is_regular_file(model))
            throw core::InputError(jobFile, "plan_dir: " + model.string() + " is missing (give the model with --model)");
    }
    in.modelFile = model.string();
    core::Mesh mesh = core::readMesh(model);
    if (mesh.empty()) throw core::InputError(model, "the model has no faces");
    for (auto& v : mesh.vertices) v = R * (v - centre) + offset;
    in.model = std::move(mesh);

    if (!resourcesDir.empty() && !in.machineName.empty()) {
        try {
            in.machine = machine::loadProfileByName(in.machineName, resourcesDir);
        } catch (const core::InputError&) {
            in.machine.reset();  // reported as a note by runVerify
        }
    }
    return in;
}

// ---------------------------------------------------------------------------------------
// Simulation

namespace {

struct FindingSink {
    VerifyResult& result;
    std::map<std::pair<int, int>, std::size_t> perProgramKind;  // (setup, kind) -> stored

    void add(VerifyFinding f)
    {
        const int k = static_cast<int>(f.kind);
        ++result.findingCounts[k];
        // Consecutive moves of one block (arc chords, or a line split in moves) are one finding.
        for (auto it = result.findings.rbegin(); it != result.findings.rend() && it - result.findings.rbegin() < 4; ++it)
            if (it->kind == f.kind && it->setup == f.setup && it->line == f.line && f.line > 0) {
                it->volume += f.volume;
                --result.findingCounts[k];
                return;
            }
        std::size_t& n = perProgramKind[{f.setup, k}];
        if (n >= kMaxFindingsPerKind) return;
        ++n;
        result.findings.push_back(std::move(f));
    }
};

std::string fmt(double v, int decimals) { return detail::roundedText(v, decimals); }

/// A move the simulation cut with, kept for re-measuring gouges (refineGouges).
struct CutRecord {
    gcode::Vec4 from, to;
    const VerifyTool* tool = nullptr;
    std::uint32_t setup = 0;  ///< index into VerifyInput::setups
};

/// Re-measures the params.remeasureGouges deepest vertices whose gouge reading is beyond
/// params.maxGouge (`partial`: there were more) on a fine local
/// stock: a box of half-size b = max(2 h, (maxGouge + 1.5 h) / 0.9) around the vertex, at
/// max(h / 10, b / 20), cut by
/// every recorded move whose flutes can reach the box (in job order; the union of the
/// sweeps does not depend on it), then measured as signedDeviation() does, with the
/// vertex's own faces for its normal. A feature finer than the grid's rays (a sharp ridge,
/// a thin fin) reads up to about half a cell deep as gouged on the full stock although no
/// tool reached it (kitten at 0.05 mm: 0.020 mm where the ball passes 0.0004 mm inside);
/// the local stock resolves it ten times finer. A reading at the local search limit
/// (0.9 b) keeps the full stock's value, which is then at least as deep; readings deeper
/// than maxGouge + 1.5 h are kept as they are (real gouges either way). Returns the
/// number of vertices re-measured; writes their deviation in place.
std::size_t refineGouges(const VerifyInput& input, const VerifyParams& params, const std::vector<CutRecord>& log,
                         std::vector<double>& deviation, double& deepestBefore, double& deepestAfter, bool& partial,
                         double& fineResolution, core::Progress& progress)
{
    const core::Mesh& model = input.model;
    // Readings deeper than the limit by more than 1.5 rays' spacing are gouges whatever
    // the finer look finds (the artefact stays within about one spacing): kept as read.
    const double deepest = params.maxGouge + 1.5 * params.resolution;
    std::vector<std::uint32_t> cand;
    for (std::size_t v = 0; v < deviation.size(); ++v)
        if (deviation[v] < -params.maxGouge && deviation[v] >= -deepest) cand.push_back(static_cast<std::uint32_t>(v));
    std::sort(cand.begin(), cand.end(), [&](std::uint32_t a, std::uint32_t b) {
        return deviation[a] != deviation[b] ? deviation[a] < deviation[b] : a < b;
    });
    const auto most = static_cast<std::size_t>(std::max(0, params.remeasureGouges));
    const bool cut = cand.size() > most;
    if (cut) cand.resize(most);
    partial = cut;
    if (cand.empty()) return 0;
    deepestBefore = -deviation[cand.front()];
    std::map<std::uint32_t, std::vector<std::size_t>> ring;  // candidate -> its faces
    for (const auto v : cand) ring[v];
    for (std::size_t f = 0; f < model.faceCount(); ++f)
        for (core::Index v : model.face(f)) {
            const auto it = ring.find(static_cast<std::uint32_t>(v));
            if (it != ring.end()) it->second.push_back(f);
        }
    const double h = params.resolution;
    // The local search (0.9 b) reaches the deepest reading re-measured; at most 40 rays
    // across the box (ten times finer than the stock when the limit is small).
    const double b = std::max(2 * h, deepest / 0.9), fine = std::max(h / 10, b / 20);
    fineResolution = fine;
    std::vector<double> refined(cand.size());
    std::vector<std::size_t> replayed(cand.size(), 0);
    auto remeasure = [&](std::size_t k) {
        const std::uint32_t v = cand[k];
        const Vec3 p = model.vertices[v];
        // The vertex's faces, renumbered: its normal as signedDeviation() takes it.
        core::Mesh local;
        std::map<core::Index, core::Index> remap;
        core::Index self = 0;
        for (const std::size_t f : ring.at(v)) {  // at(): a read, from many threads
            std::vector<core::Index> ids;
            for (core::Index w : model.face(f)) {
                auto [it, added] = remap.try_emplace(w, static_cast<core::Index>(local.vertexCount()));
                if (added) local.addVertex(model.vertices[w]);
                ids.push_back(it->second);
            }
            local.addFace(ids);
        }
        self = remap.at(v);
        // The box of fresh material around the vertex.
        core::Mesh box;
        for (int c = 0; c < 8; ++c)
            box.addVertex(p + b * Vec3((c & 1) ? 1 : -1, (c & 2) ? 1 : -1, (c & 4) ? 1 : -1));
        const int quads[6][4] = {{0, 2, 3, 1}, {4, 5, 7, 6}, {0, 1, 5, 4}, {2, 6, 7, 3}, {0, 4, 6, 2}, {1, 3, 7, 5}};
        for (const auto& q : quads) {
            box.addTriangle(static_cast<core::Index>(q[0]), static_cast<core::Index>(q[1]), static_cast<core::Index>(q[2]));
            box.addTriangle(static_cast<core::Index>(q[0]), static_cast<core::Index>(q[2]), static_cast<core::Index>(q[3]));
        }
        DexelStock fineStock = DexelStock::fromMesh(box, fine);
        std::vector<DexelStock::SimMove> moves;
        const double corner = b * std::sqrt(3.0);
        for (const CutRecord& r : log) {
            const VerifySetup& setup = input.setups[r.setup];
            const SimCutter& cutter = r.tool->cutter;
            const double reach = cutter.fluteLength + 0.5 * cutter.diameter + corner;
            const Vec3 from(r.from.x, r.from.y, r.from.z), to(r.to.x, r.to.y, r.to.z);
            DexelStock::SimMove sm;
            sm.cutter = &cutter;
            sm.from = r.from;
            sm.to = r.to;
            sm.chordTolerance = params.chordTolerance;
            // A straight move's tool lies in the box of its tip path grown by the radius
            // across and by the flute length upwards (work frame).
            auto misses = [&](const Vec3& w) {
                const double R = 0.5 * cutter.diameter;
                return w.x() + corner < std::min(from.x(), to.x()) - R || w.x() - corner > std::max(from.x(), to.x()) + R ||
                       w.y() + corner < std::min(from.y(), to.y()) - R || w.y() - corner > std::max(from.y(), to.y()) + R ||
                       w.z() + corner < std::min(from.z(), to.z()) ||
                       w.z() - corner > std::max(from.z(), to.z()) + cutter.fluteLength;
            };
            if (setup.kind == VerifySetup::Kind::Side) {
                if (r.from.a == r.to.a) {
                    if (misses(rotateX(p, r.from.a))) continue;
                } else {
                    // A rotary move: only the pieces (in its own linear (x, y, z, a)
                    // parameter) where the tip passes within reach of the box. Samples every
                    // degree and at most 0.5 mm of tip travel; each piece grows by one sample
                    // and the test by the most the distance changes between samples.
                    const double rp = std::hypot(p.y(), p.z());
                    const double turn = std::abs(r.to.a - r.from.a), travel = (to - from).norm();
                    const int n = std::clamp(static_cast<int>(std::ceil(std::max(turn, 2 * travel))), 1, 100000);
                    const double slack = (turn / n) * (kPi / 180) * rp + travel / n;
                    auto at = [&](double t) {
                        return gcode::Vec4{r.from.x + t * (r.to.x - r.from.x), r.from.y + t * (r.to.y - r.from.y),
                                           r.from.z + t * (r.to.z - r.from.z), r.from.a + t * (r.to.a - r.from.a)};
                    };
                    auto near = [&](int i) {
                        const gcode::Vec4 q = at(static_cast<double>(i) / n);
                        return (rotateX(p, q.a) - Vec3(q.x, q.y, q.z)).norm() <= reach + slack;
                    };
                    for (int i = 0; i <= n;) {
                        if (!near(i)) {
                            ++i;
                            continue;
                        }
                        int j = i;
                        while (j < n && near(j + 1)) ++j;
                        DexelStock::SimMove piece = sm;
                        piece.from = at(static_cast<double>(std::max(0, i - 1)) / n);
                        piece.to = at(static_cast<double>(std::min(n, j + 1)) / n);
                        moves.push_back(piece);
                        i = j + 1;
                    }
                    continue;
                }
            } else {
                if (misses(setup.rotation * p + setup.offset)) continue;
                sm.fixedFrame = true;
                sm.stockToWorkRotation = setup.rotation;
                sm.offset = setup.offset;
            }
            moves.push_back(sm);
        }
        fineStock.simulate(moves);
        core::NullProgress quiet;
        const double limit = 0.9 * b;
        const double d = signedDeviation(fineStock, local, limit, quiet)[self];
        refined[k] = std::abs(d) >= limit * (1 - 1e-9) ? std::min(deviation[v], d) : d;
        replayed[k] = moves.size();
    };
    // In chunks, deepest first, with a progress report (and cancel) between them. The
    // replayed moves have a budget, a quarter of the job's (at least 50,000): past it the
    // rest keep their readings. Counts, not times: the same vertices on every run.
    constexpr std::size_t kChunk = 16;
    const std::size_t budget = std::max<std::size_t>(50000, log.size() / 4);
    std::size_t done = 0, spent = 0;
    while (done < cand.size() && spent <= budget) {
        const std::size_t end = std::min(cand.size(), done + kChunk);
        tbb::parallel_for(done, end, remeasure);
        for (std::size_t k = done; k < end; ++k) spent += replayed[k];
        done = end;
        progress.report(static_cast<double>(done) / static_cast<double>(cand.size()), "re-measuring gouges");
    }
    if (done < cand.size()) partial = true;
    deepestAfter = 0.0;
    for (std::size_t k = 0; k < done; ++k) {
        deviation[cand[k]] = refined[k];
        deepestAfter = std::max(deepestAfter, -refined[k]);
    }
    return done;
}

} // namespace

VerifyResult runVerify(const VerifyInput& input, const VerifyParams& params, core::Progress& progress)
{
    verifyParamTable().validate(params, "verify");
    if (input.setups.empty()) throw core::InputError("verify: the job has no setup");
    if (input.model.empty()) throw core::InputError("verify: the model has no faces");
    input.model.validate("verify model");

    VerifyResult result;
    DexelStock stock = DexelStock::cylinder(input.stockDiameter, input.stockLength, params.resolution);
    result.stockVolume = stock.volume();
    const double R = input.stockDiameter / 2;
    FindingSink sink{result, {}};

    // Simulation effort per program, for the progress fractions: its block count.
    std::size_t totalBlocks = 0;
    for (const auto& s : input.setups) totalBlocks += s.program.blocks.size() + 1;
    std::size_t blocksDone = 0;
    const double simShare = 0.8;

    std::optional<gcode::MachineState> state;
    if (!input.machine)
        result.notes.push_back(input.machineName.empty()
                                   ? "no machine named in job.json: travel and A limits not checked"
                                   : "machine profile '" + input.machineName + "' not found: travel and A limits not checked");

    std::vector<CutRecord> cutLog;  // every simulated move, for refineGouges()
    for (const VerifySetup& setup : input.setups) {
        const auto setupIndex = static_cast<std::uint32_t>(&setup - input.setups.data());
        const bool side = setup.kind == VerifySetup::Kind::Side;
        const std::string stage = "simulating " + setup.file;
        progress.report(simShare * static_cast<double>(blocksDone) / static_cast<double>(totalBlocks), stage);
        // Park position: above the stock's highest point in this setup's work frame.
        double top = R;
        if (!side) {
            top = -std::numeric_limits<double>::infinity();
            for (int c = 0; c < 8; ++c) {
                const Vec3 p((c & 1) ? input.stockLength : 0.0, (c & 2) ? R : -R, (c & 4) ? R : -R);
                top = std::max(top, (setup.rotation * p + setup.offset).z());
            }
        }
        gcode::InterpretParams ip;
        ip.arcTolerance = params.chordTolerance;
        ip.manualToolChangeAtPause = true; // GRBL-family programs: "T<n> M0" is the tool change
        const gcode::Vec4 park{0.0, 0.0, top + params.parkHeight, state ? state->position.a : 0.0};
        if (state) {
            ip.initialState = *state;
            ip.initialState->position = park;
        } else {
            ip.startPosition = park;
        }
        const gcode::InterpretResult run = gcode::interpret(setup.program, ip, nullptr);
        state = run.finalState;
        for (const auto& e : run.errors) {
            VerifyFinding f;
            f.kind = VerifyFinding::Kind::ProgramError;
            f.setup = setup.index;
            f.program = setup.file;
            f.line = e.line;
            f.message = e.message;
            sink.add(std::move(f));
        }

        VerifyProgramStats stats;
        stats.program = setup.file;
        const auto t0 = std::chrono::steady_clock::now();
        auto toStock = [&](const gcode::Vec4& w) {
            const Vec3 p(w.x, w.y, w.z);
            return side ? rotateX(p, -w.a) : Vec3(setup.rotation.transpose() * (p - setup.offset));
        };
        auto finding = [&](VerifyFinding::Kind kind, const gcode::Move& m, std::string message, double volume) {
            VerifyFinding f;
            f.kind = kind;
            f.setup = setup.index;
            f.program = setup.file;
            f.line = m.line;
            f.message = std::move(message);
            f.volume = volume;
            f.where = toStock(m.end);
            f.hasWhere = true;
            sink.add(std::move(f));
        };
        std::array<double, 3> lo, hi;
        lo.fill(std::numeric_limits<double>::infinity());
        hi.fill(-std::numeric_limits<double>::infinity());
        std::array<bool, 3> travelReported{false, false, false};
        bool zRangeReported = false, yRangeReported = false, aReported = false;
        std::map<int, bool> unknownToolReported;
        int lastLine = 0;
        auto findTool = [&](int id) {
            const VerifyTool* found = nullptr;
            for (const auto& t : input.tools)
                if (t.id == id) found = &t;
            return found;
        };
        // The moves go to the stock in batches (DexelStock::simulate: the same figures as
        // cut() and collisionVolume() move by move, with the grids as parallel streams);
        // the checks below then read each move's figures in program order.
        constexpr std::size_t kBatch = 4096;
        constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
        std::vector<DexelStock::SimMove> batch;
        std::vector<DexelStock::SimOutcome> outcomes;
        std::vector<std::size_t> slot;
        std::size_t batchBegin = 0, batchEnd = 0;
        auto simulateBatch = [&](std::size_t begin) {
            batchBegin = begin;
            batchEnd = std::min(run.moves.size(), begin + kBatch);
            batch.clear();
            slot.assign(batchEnd - batchBegin, kNone);
            for (std::size_t k = batchBegin; k < batchEnd; ++k) {
                const gcode::Move& m = run.moves[k];
                const bool rapid = m.kind == gcode::Move::Rapid || m.kind == gcode::Move::Home;
                if (!rapid && m.kind != gcode::Move::Feed && m.kind != gcode::Move::ArcFeed) continue;
                if (m.start == m.end) continue;
                const VerifyTool* tool = findTool(m.tool);
                if (!tool) continue;
                DexelStock::SimMove sm;
                sm.cutter = &tool->cutter;
                sm.from = m.start;
                sm.to = m.end;
                sm.chordTolerance = params.chordTolerance;
                if (!side) {
                    sm.fixedFrame = true;
                    sm.stockToWorkRotation = setup.rotation;
                    sm.offset = setup.offset;
                }
                if (tool->stickout > tool->cutter.fluteLength)
                    sm.contacts[static_cast<std::size_t>(sm.contactCount++)] = {
                        tool->cutter, tool->stickout - tool->cutter.fluteLength, params.collisionSpacing};
                if (tool->holderDiameter > 0 && tool->holderLength > 0) {
                    SimCutter holder = tool->cutter;
                    holder.fluteLength = tool->stickout;
                    holder.shankDiameter = tool->holderDiameter;
                    sm.contacts[static_cast<std::size_t>(sm.contactCount++)] = {holder, tool->holderLength,
                                                                               params.holderSpacing};
                }
                slot[k - batchBegin] = batch.size();
                batch.push_back(sm);
                cutLog.push_back({m.start, m.end, tool, setupIndex});
            }
            outcomes = stock.simulate(batch);
        };
        for (std::size_t moveIndex = 0; moveIndex < run.moves.size(); ++moveIndex) {
            if (moveIndex >= batchEnd) simulateBatch(moveIndex);
            const gcode::Move& m = run.moves[moveIndex];
            if (m.line != lastLine) {
                lastLine = m.line;
                ++blocksDone;
                if ((blocksDone & 1023) == 0)
                    progress.report(simShare * static_cast<double>(blocksDone) / static_cast<double>(totalBlocks), stage);
            }
            const bool rapid = m.kind == gcode::Move::Rapid || m.kind == gcode::Move::Home;
            if (!rapid && m.kind != gcode::Move::Feed && m.kind != gcode::Move::ArcFeed) continue;
            ++stats.moves;
            // Travel (the extent of the positions the program visits) and A limits.
            if (input.machine) {
                const machine::MachineProfile& mp = *input.machine;
                const double travel[3] = {mp.x.travel, mp.y.travel, mp.z.travel};
                const double end[3] = {m.end.x, m.end.y, m.end.z};
                for (int a = 0; a < 3; ++a) {
                    lo[a] = std::min(lo[a], end[a]);
                    hi[a] = std::max(hi[a], end[a]);
                    if (!travelReported[a] && hi[a] - lo[a] > travel[a] + 1e-9) {
                        travelReported[a] = true;
                        finding(VerifyFinding::Kind::OutsideTravel, m,
                                std::string("the program spans ") + fmt(hi[a] - lo[a], 3) + " mm along " + "XYZ"[a] +
                                    ", more than the machine's " + fmt(travel[a], 3) + " mm travel",
                                0.0);
                    }
                }
                if (side) {
                    if (!zRangeReported && (m.end.z < -mp.a.centreHeight || m.end.z > mp.z.travel - mp.a.centreHeight)) {
                        zRangeReported = true;
                        finding(VerifyFinding::Kind::OutsideTravel, m,
                                "Z " + fmt(m.end.z, 3) + " mm (above the rotation axis) is outside [" +
                                    fmt(-mp.a.centreHeight, 3) + ", " + fmt(mp.z.travel - mp.a.centreHeight, 3) +
                                    "] mm: the axis is " + fmt(mp.a.centreHeight, 3) + " mm above the table",
                                0.0);
                    }
                    if (!yRangeReported && (m.end.y < -mp.a.centreY || m.end.y > mp.y.travel - mp.a.centreY)) {
                        yRangeReported = true;
                        finding(VerifyFinding::Kind::OutsideTravel, m,
                                "Y " + fmt(m.end.y, 3) + " mm (from the rotation axis) is outside the Y travel", 0.0);
                    }
                    if (!mp.a.continuous && !aReported && (m.end.a < mp.a.minAngle || m.end.a > mp.a.maxAngle)) {
                        aReported = true;
                        finding(VerifyFinding::Kind::ALimit, m,
                                "A " + fmt(m.end.a, 3) + " deg is outside the machine's [" + fmt(mp.a.minAngle, 3) + ", " +
                                    fmt(mp.a.maxAngle, 3) + "] deg",
                                0.0);
                    }
                }
            }
            if (m.start == m.end) continue;
            const VerifyTool* tool = findTool(m.tool);
            if (!tool) {
                if (!unknownToolReported[m.tool]) {
                    unknownToolReported[m.tool] = true;
                    finding(VerifyFinding::Kind::ProgramError, m,
                            m.tool == 0 ? "a move with no tool in the spindle (no T.. M6 before it): not simulated"
                                        : "tool T" + std::to_string(m.tool) + " is not in job.json: its moves are not simulated",
                            0.0);
                }
                continue;
            }
            const DexelStock::SimOutcome& outcome = outcomes[slot[moveIndex - batchBegin]];
            const double removed = outcome.removed;
            stats.removedVolume += removed;
            if (rapid && removed > params.crashVolume)
                finding(VerifyFinding::Kind::RapidThroughMaterial, m,
                        "rapid move through the stock (" + fmt(removed, 3) + " mm^3 of material in its way)", removed);
            if (!rapid && m.spindle == 0.0 && removed > params.crashVolume)
                finding(VerifyFinding::Kind::SpindleOff, m,
                        "cutting with the spindle off (" + fmt(removed, 3) + " mm^3 removed)", removed);
            int contactIndex = 0;  // the contacts in the order simulateBatch() listed them
            if (tool->stickout > tool->cutter.fluteLength) {
                const double v = outcome.contact[static_cast<std::size_t>(contactIndex++)];
                if (v > params.crashVolume)
                    finding(VerifyFinding::Kind::CutAboveFlutes, m,
                            "the shank above the " + fmt(tool->cutter.fluteLength, 2) + " mm flutes of T" +
                                std::to_string(tool->id) + " meets " + fmt(v, 3) + " mm^3 of material (cut too deep)",
                            v);
            }
            if (tool->holderDiameter > 0 && tool->holderLength > 0) {
                const double v = outcome.contact[static_cast<std::size_t>(contactIndex++)];
                if (v > params.crashVolume)
                    finding(VerifyFinding::Kind::HolderContact, m,
                            "the tool holder (" + fmt(tool->holderDiameter, 1) + " mm, " + fmt(tool->stickout, 1) +
                                " mm above the tip) meets " + fmt(v, 3) + " mm^3 of material",
                            v);
            }
        }
        stats.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        result.moves += stats.moves;
        result.programs.push_back(stats);
        blocksDone = 0;
        for (const auto& s : input.setups) {
            blocksDone += s.program.blocks.size() + 1;
            if (&s == &setup) break;
        }
    }
    result.finalVolume = stock.volume();
    result.memoryBytes = stock.memoryBytes();

    {
        core::SubProgress sub(progress, simShare, 0.9);
        result.simulated = stock.mesh(std::max(params.meshCell, params.resolution), sub);
    }

    // Deviation and its figures.
    {
        core::SubProgress sub(progress, 0.9, 0.97);
        result.deviation = signedDeviation(stock, input.model, params.searchDistance, sub);
    }
    {
        double before = 0, after = 0;
        bool partial = false;
        double fine = 0;
        core::SubProgress sub(progress, 0.97, 1.0);
        const std::size_t n = refineGouges(input, params, cutLog, result.deviation, before, after, partial, fine, sub);
        if (n > 0)
            result.notes.push_back(
                std::to_string(n) + " gouge reading(s) beyond " + fmt(params.maxGouge, 3) + " mm re-measured on " +
                fmt(fine, 4) + " mm local stocks cut by the moves within reach (features finer than the " +
                fmt(params.resolution, 3) + " mm rays read as gouged): the deepest of them " + fmt(before, 4) + " -> " +
                fmt(after, 4) + " mm" + (partial ? " (the deepest " + std::to_string(n) + " only; the others keep their readings)" : ""));
    }
    const core::Mesh& model = input.model;
    // Which rule makes the reachable surface (verify.hpp): the declared faces, when job.json
    // lists them for a model of this many faces, else the declared area.
    result.reachByFaces = input.hasUnreachableFaces && input.unreachableFacesOf == model.faceCount();
    if (!input.hasUnreachableFaces)
        result.notes.push_back("job.json does not list the unreachable faces (a job written by an older Fresa): the "
                               "reachable share takes the declared unreachable area out of the surface, as if all of it "
                               "were leftover; run `fresa job` again for the per-face figures");
    else if (!result.reachByFaces)
        result.notes.push_back("job.json lists unreachable faces of a model with " + std::to_string(input.unreachableFacesOf) +
                               " faces, but the model has " + std::to_string(model.faceCount()) +
                               ": the reachable share takes the declared unreachable area out of the surface instead");
    std::vector<char> declaredFace;
    if (result.reachByFaces) {
        declaredFace.assign(model.faceCount(), 0);
        for (auto f : input.unreachableFaces) declaredFace[f] = 1;
    }
    result.vertexArea.assign(model.vertexCount(), 0.0);
    std::vector<double> declaredVertexArea(model.vertexCount(), 0.0);  // the share of the declared faces
    std::vector<Vec3> normal(model.vertexCount(), Vec3::Zero());
    double declaredFaceArea = 0;
    for (std::size_t f = 0; f < model.faceCount(); ++f) {
        const Vec3 va = model.faceVectorArea(f);
        const auto face = model.face(f);
        const double share = 0.5 * va.norm() / static_cast<double>(face.size());  // Newell: twice the area
        const bool declared = !declaredFace.empty() && declaredFace[f];
        if (declared) declaredFaceArea += 0.5 * va.norm();
        for (core::Index v : face) {
            result.vertexArea[v] += share;
            if (declared) declaredVertexArea[v] += share;
            normal[v] += va;
        }
    }
    result.histogramEdges = {-1.0, -0.5, -0.2, -0.1, -0.05, -0.02, 0.02, 0.05, 0.1, 0.2, 0.5, 1.0};
    result.histogramArea.assign(result.histogramEdges.size() + 1, 0.0);
    // Milling direction of each setup in the stock frame: side Rx(-a) e_z, end R^T e_z.
    std::vector<Vec3> dirs;
    for (const auto& s : input.setups)
        dirs.push_back(s.kind == VerifySetup::Kind::Side ? rotateX(Vec3::UnitZ(), -s.aDeg)
                                                         : Vec3(s.rotation.row(2).transpose()));
    std::vector<LeftoverRegion> regions(input.setups.size());
    for (std::size_t k = 0; k < input.setups.size(); ++k) {
        regions[k].setup = input.setups[k].index;
        regions[k].name = input.setups[k].name;
        regions[k].declaredUnreachable = input.setups[k].unreachableArea;
        result.declaredUnreachable += input.setups[k].unreachableArea;
    }
    if (input.declaredUnreachable >= 0) result.declaredUnreachable = input.declaredUnreachable;
    if (result.reachByFaces) result.declaredUnreachable = declaredFaceArea;
    double minDev = 0.0, maxDev = 0.0;
    for (std::size_t v = 0; v < model.vertexCount(); ++v) {
        const double a = result.vertexArea[v];
        if (!(a > 0)) continue;
        const double d = result.deviation[v];
        const double aDeclared = declaredVertexArea[v], aReachable = std::max(0.0, a - aDeclared);
        result.surfaceArea += a;
        if (result.reachByFaces) result.reachableArea += aReachable;
        if (std::abs(d) <= params.tolerance) {
            result.withinArea += a;
            if (result.reachByFaces) result.reachableWithinArea += aReachable;
        } else if (d < 0) result.gougeArea += a;
        else {
            result.leftoverArea += a;
            if (result.reachByFaces) {
                result.declaredLeftoverArea += aDeclared;
                result.realLeftoverArea += aReachable;
            }
            std::size_t best = 0;
            double bestDot = -2;
            const Vec3 n = normal[v].normalized();
            for (std::size_t k = 0; k < dirs.size(); ++k)
                if (n.dot(dirs[k]) > bestDot) {
                    bestDot = n.dot(dirs[k]);
                    best = k;
                }
            regions[best].area += a;
            regions[best].realArea += result.reachByFaces ? aReachable : a;
            regions[best].centroid += a * model.vertices[v];
            regions[best].maxDeviation = std::max(regions[best].maxDeviation, d);
        }
        const auto bin = std::upper_bound(result.histogramEdges.begin(), result.histogramEdges.end(), d) -
                         result.histogramEdges.begin();
        result.histogramArea[bin] += a;
        if (d < minDev) {
            minDev = d;
            result.maxGougeAt = model.vertices[v];
        }
        maxDev = std::max(maxDev, d);
    }
    result.maxGouge = -minDev;
    result.maxLeftover = maxDev;
    const double clampAt = params.searchDistance * (1 - 1e-9);
    if (result.maxGouge >= clampAt || result.maxLeftover >= clampAt)
        result.notes.push_back("some deviations reach the search distance (" + fmt(params.searchDistance, 3) +
                               " mm) and are clamped there: the real gouge or leftover is at least that deep");
    for (auto& r : regions)
        if (r.area > 0) {
            r.centroid /= r.area;
            result.leftover.push_back(r);
        }
    result.withinShare = result.surfaceArea > 0 ? 100.0 * result.withinArea / result.surfaceArea : 0.0;
    if (!result.reachByFaces) {
        // The area rule: the declared area counts as leftover (at most all of it).
        result.reachableArea = std::max(result.surfaceArea - result.declaredUnreachable, result.withinArea);
        result.reachableWithinArea = result.withinArea;
        result.declaredLeftoverArea = std::min(result.leftoverArea, result.declaredUnreachable);
        result.realLeftoverArea = result.leftoverArea - result.declaredLeftoverArea;
        for (auto& r : result.leftover) r.realArea = std::max(0.0, r.area - r.declaredUnreachable);
    }
    result.reachableWithinShare =
        result.reachableArea > 0 ? 100.0 * result.reachableWithinArea / result.reachableArea : 0.0;
    std::size_t findings = 0;
    for (auto c : result.findingCounts) findings += c;
    result.passed = findings == 0 && result.maxGouge <= params.maxGouge &&
                    result.reachableWithinShare >= params.minWithinShare;
    progress.report(1.0, "deviation");
    return result;
}

// ---------------------------------------------------------------------------------------
// Pictures

namespace {

void pngWrite(png_structp png, png_bytep data, png_size_t length)
{
    auto* out = static_cast<std::string*>(png_get_io_ptr(png));
    out->append(reinterpret_cast<const char*>(data), length);
}

void pngFlush(png_structp) {}

void pngWarning(png_structp, png_const_charp) {}

/// libpng reports errors by longjmp to the setjmp in writePngRows: no C++ object with a
/// destructor lives between the two.
bool writePngRows(png_structp png, png_infop info, const Image& image, std::string* out)
{
    if (setjmp(png_jmpbuf(png))) return false;
    png_set_write_fn(png, out, pngWrite, pngFlush);
    png_set_IHDR(png, info, static_cast<png_uint_32>(image.width), static_cast<png_uint_32>(image.height), 8,
                 PNG_COLOR_TYPE_RGB, PNG_INTERLACE_NONE, PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
    png_write_info(png, info);
    for (int y = 0; y < image.height; ++y)
        png_write_row(png, const_cast<png_bytep>(image.rgb.data() + static_cast<std::size_t>(y) * image.width * 3));
    png_write_end(png, nullptr);
    return true;
}

} // namespace

std::string encodePng(const Image& image)
{
    if (image.width <= 0 || image.height <= 0 ||
        image.rgb.size() != static_cast<std::size_t>(image.width) * image.height * 3)
        throw core::UsageError("PNG: image size and pixel buffer do not match");
    std::string out;
    png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, nullptr, nullptr, pngWarning);
    png_infop info = png ? png_create_info_struct(png) : nullptr;
    const bool ok = info && writePngRows(png, info, image, &out);
    png_destroy_write_struct(&png, &info);
    if (!ok) throw core::OutputError("<png>", "the PNG encoder failed (out of memory?)");
    return out;
}

namespace {

/// The camera of one view: screen right, up and towards the viewer, and the scale.
struct Camera {
    Vec3 right, up, toward, centre;
    double scale = 1;  ///< px per mm
    int size = 0;
    Eigen::Vector3d project(const Vec3& p) const
    {
        const Vec3 q = p - centre;
        return {size / 2.0 + q.dot(right) * scale, size / 2.0 - q.dot(up) * scale, q.dot(toward)};
    }
};

Camera cameraOf(const Vec3& viewDir, const Vec3& upHint, const Vec3& centre, double radius, int size)
{
    Camera c;
    c.toward = viewDir.normalized();
    c.up = (upHint - upHint.dot(c.toward) * c.toward).normalized();
    c.right = c.up.cross(c.toward);
    c.centre = centre;
    c.size = size;
    c.scale = 0.5 * size / radius;
    return c;
}

} // namespace

Image renderMesh(const core::Mesh& mesh, const std::vector<Eigen::Vector3f>& vertexColour, const Vec3& viewDir,
                 const Vec3& up, const Vec3& centre, double radius, int size)
{
    if (size < 16 || size > 4096) throw core::UsageError("render: image size must lie in [16, 4096] px");
    if (!(radius > 0) || !std::isfinite(radius)) throw core::UsageError("render: radius must be > 0 mm");
    if (!(viewDir.norm() > 0) || std::abs(viewDir.normalized().dot(up.normalized())) > 0.999)
        throw core::UsageError("render: view direction must be non-zero and not along the up direction");
    if (!vertexColour.empty() && vertexColour.size() != mesh.vertexCount())
        throw core::UsageError("render: one colour per vertex expected");
    const Camera cam = cameraOf(viewDir, up, centre, radius, size);
    Image img;
    img.width = img.height = size;
    img.rgb.assign(static_cast<std::size_t>(size) * size * 3, 0);
    for (std::size_t i = 0; i < img.rgb.size(); i += 3) {
        img.rgb[i] = 250;
        img.rgb[i + 1] = 250;
        img.rgb[i + 2] = 246;
    }
    std::vector<float> depth(static_cast<std::size_t>(size) * size, -std::numeric_limits<float>::infinity());
    std::vector<Eigen::Vector3d> proj(mesh.vertexCount());
    for (std::size_t v = 0; v < mesh.vertexCount(); ++v) proj[v] = cam.project(mesh.vertices[v]);
    const Eigen::Vector3f grey(0.78f, 0.76f, 0.72f);
    for (const auto& t : mesh.triangles()) {
        const Eigen::Vector3d &a = proj[t[0]], &b = proj[t[1]], &c = proj[t[2]];
        const Vec3 n = (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
        const double len = n.norm();
        if (!(len > 0)) continue;
        // Two-sided Lambert with a light from the viewer, plus ambient.
        const float shade = static_cast<float>(0.3 + 0.7 * std::abs(n.dot(cam.toward)) / len);
        const double area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
        if (std::abs(area) < 1e-12) continue;
        const int x0 = std::max(0, static_cast<int>(std::floor(std::min({a.x(), b.x(), c.x()}))));
        const int x1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.x(), b.x(), c.x()}))));
        const int y0 = std::max(0, static_cast<int>(std::floor(std::min({a.y(), b.y(), c.y()}))));
        const int y1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({a.y(), b.y(), c.y()}))));
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                const double px = x + 0.5, py = y + 0.5;
                const double w0 = ((b.x() - px) * (c.y() - py) - (b.y() - py) * (c.x() - px)) / area;
                const double w1 = ((c.x() - px) * (a.y() - py) - (c.y() - py) * (a.x() - px)) / area;
                const double w2 = 1.0 - w0 - w1;
                if (w0 < 0 || w1 < 0 || w2 < 0) continue;
                const auto z = static_cast<float>(w0 * a.z() + w1 * b.z() + w2 * c.z());
                const std::size_t pix = static_cast<std::size_t>(y) * size + x;
                if (z <= depth[pix]) continue;
                depth[pix] = z;
                Eigen::Vector3f col = grey;
                if (!vertexColour.empty())
                    col = static_cast<float>(w0) * vertexColour[t[0]] + static_cast<float>(w1) * vertexColour[t[1]] +
                          static_cast<float>(w2) * vertexColour[t[2]];
                for (int k = 0; k < 3; ++k)
                    img.rgb[pix * 3 + k] =
                        static_cast<unsigned char>(std::clamp(std::lround(255.0f * shade * col[k]), 0L, 255L));
            }
    }
    return img;
}

namespace {

/// Deviation colours: blue gouge, green within tolerance, yellow to red leftover.
Eigen::Vector3f deviationColour(double d, double tol)
{
    if (std::abs(d) <= tol) return {0.35f, 0.78f, 0.38f};
    if (d < 0) {
        const auto s = static_cast<float>(std::min(1.0, (-d - tol) / (4 * tol)));
        return {0.45f * (1 - s), 0.6f * (1 - s) + 0.1f * s, 1.0f - 0.3f * s};
    }
    const auto s = static_cast<float>(std::min(1.0, (d - tol) / std::max(1.0 - tol, tol)));
    return {1.0f, 0.9f * (1 - s) + 0.1f * s, 0.2f * (1 - s)};
}

/// Four views round the X axis (from +Z, +Y, -Z, -Y; X up), side by side.
struct Views {
    Vec3 centre;
    double radius;
    int size;
    std::array<Vec3, 4> dirs{Vec3(0, 0, 1), Vec3(0, 1, 0), Vec3(0, 0, -1), Vec3(0, -1, 0)};
};

Image strip(const core::Mesh& mesh, const std::vector<Eigen::Vector3f>& colours, const Views& v,
            const std::vector<std::pair<Vec3, Eigen::Vector3f>>& marks = {})
{
    Image out;
    out.width = 4 * v.size;
    out.height = v.size;
    out.rgb.assign(static_cast<std::size_t>(out.width) * out.height * 3, 0);
    for (int k = 0; k < 4; ++k) {
        Image img = renderMesh(mesh, colours, v.dirs[k], Vec3::UnitX(), v.centre, v.radius, v.size);
        const Camera cam = cameraOf(v.dirs[k], Vec3::UnitX(), v.centre, v.radius, v.size);
        // Marks on the side facing this view, as hollow squares.
        for (const auto& [p, col] : marks) {
            if ((p - v.centre).dot(cam.toward) < -0.25 * v.radius) continue;
            const Eigen::Vector3d q = cam.project(p);
            const int cx = static_cast<int>(q.x()), cy = static_cast<int>(q.y()), r = std::max(3, v.size / 80);
            for (int y = cy - r; y <= cy + r; ++y)
                for (int x = cx - r; x <= cx + r; ++x) {
                    if (x < 0 || y < 0 || x >= v.size || y >= v.size) continue;
                    if (std::abs(x - cx) < r - 1 && std::abs(y - cy) < r - 1) continue;
                    const std::size_t pix = static_cast<std::size_t>(y) * v.size + x;
                    for (int c = 0; c < 3; ++c) img.rgb[pix * 3 + c] = static_cast<unsigned char>(255 * col[c]);
                }
        }
        for (int y = 0; y < v.size; ++y)
            std::copy_n(img.rgb.begin() + static_cast<std::ptrdiff_t>(y) * v.size * 3, v.size * 3,
                        out.rgb.begin() + (static_cast<std::ptrdiff_t>(y) * out.width + k * v.size) * 3);
    }
    return out;
}

Eigen::Vector3f kindColour(VerifyFinding::Kind k)
{
    switch (k) {
    case VerifyFinding::Kind::RapidThroughMaterial: return {0.85f, 0.1f, 0.1f};
    case VerifyFinding::Kind::CutAboveFlutes: return {0.9f, 0.45f, 0.0f};
    case VerifyFinding::Kind::HolderContact: return {0.6f, 0.0f, 0.6f};
    case VerifyFinding::Kind::SpindleOff: return {0.1f, 0.3f, 0.9f};
    default: return {0.1f, 0.1f, 0.1f};
    }
}

nlohmann::ordered_json vecJson(const Vec3& v) { return {std::round(v.x() * 1e4) / 1e4, std::round(v.y() * 1e4) / 1e4, std::round(v.z() * 1e4) / 1e4}; }

double r6(double v) { return std::round(v * 1e6) / 1e6; }

std::string html(const std::string& text) { return detail::htmlEscape(text); }

/// Where on the stock a point is, in words: x along the axis and the angle round it.
std::string placeOf(const Vec3& p)
{
    double angle = std::atan2(p.y(), p.z()) * 180.0 / kPi;  // 0 deg: +Z of the stock frame
    if (angle < 0) angle += 360;
    return "x " + fmt(p.x(), 1) + " mm, " + fmt(angle, 0) + " deg round the axis from +Z, " +
           fmt(std::hypot(p.y(), p.z()), 1) + " mm from it";
}

} // namespace

std::string verifyJson(const VerifyInput& input, const VerifyParams& params, const VerifyResult& r)
{
    nlohmann::ordered_json j;
    j["format"] = "fresa-verify";
    j["version"] = 1;
    j["passed"] = r.passed;
    nlohmann::ordered_json p = nlohmann::ordered_json::object();
    for (const auto& e : verifyParamTable().entries()) p[e.info.name] = verifyParamTable().get(params, e);
    j["parameters"] = p;
    j["model"] = input.modelFile;
    j["machine"] = input.machineName;
    j["stock"] = {{"diameter_mm", input.stockDiameter}, {"length_mm", input.stockLength}};
    j["simulation"] = {{"moves", r.moves},
                       {"stock_volume_mm3", r6(r.stockVolume)},
                       {"final_volume_mm3", r6(r.finalVolume)},
                       {"removed_volume_mm3", r6(r.stockVolume - r.finalVolume)},
                       {"dexel_memory_bytes", r.memoryBytes},
                       {"simulated_triangles", r.simulated.faceCount()}};
    nlohmann::ordered_json progs = nlohmann::ordered_json::array();
    for (const auto& ps : r.programs)
        progs.push_back({{"program", ps.program}, {"moves", ps.moves}, {"removed_volume_mm3", r6(ps.removedVolume)}});
    j["programs"] = progs;
    nlohmann::ordered_json dev;
    dev["surface_area_mm2"] = r6(r.surfaceArea);
    dev["within_tolerance_area_mm2"] = r6(r.withinArea);
    dev["within_tolerance_percent"] = r6(r.withinShare);
    dev["reachable_within_tolerance_percent"] = r6(r.reachableWithinShare);
    dev["gouge_area_mm2"] = r6(r.gougeArea);
    dev["leftover_area_mm2"] = r6(r.leftoverArea);
    dev["declared_unreachable_area_mm2"] = r6(r.declaredUnreachable);
    dev["reach_rule"] = r.reachByFaces ? "faces" : "area";
    dev["reachable_area_mm2"] = r6(r.reachableArea);
    dev["reachable_within_tolerance_area_mm2"] = r6(r.reachableWithinArea);
    dev["declared_leftover_area_mm2"] = r6(r.declaredLeftoverArea);
    dev["real_leftover_area_mm2"] = r6(r.realLeftoverArea);
    dev["unexplained_leftover_area_mm2"] = r6(r.realLeftoverArea);
    dev["max_gouge_mm"] = r6(r.maxGouge);
    dev["max_gouge_at_mm"] = vecJson(r.maxGougeAt);
    dev["max_leftover_mm"] = r6(r.maxLeftover);
    nlohmann::ordered_json hist = nlohmann::ordered_json::array();
    for (std::size_t b = 0; b < r.histogramArea.size(); ++b) {
        nlohmann::ordered_json bin;
        bin["from_mm"] = b == 0 ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(r.histogramEdges[b - 1]);
        bin["to_mm"] = b == r.histogramEdges.size() ? nlohmann::ordered_json(nullptr)
                                                    : nlohmann::ordered_json(r.histogramEdges[b]);
        bin["area_mm2"] = r6(r.histogramArea[b]);
        bin["percent"] = r6(r.surfaceArea > 0 ? 100 * r.histogramArea[b] / r.surfaceArea : 0.0);
        hist.push_back(bin);
    }
    dev["histogram"] = hist;
    nlohmann::ordered_json left = nlohmann::ordered_json::array();
    for (const auto& l : r.leftover)
        left.push_back({{"setup", l.setup},
                        {"name", l.name},
                        {"area_mm2", r6(l.area)},
                        {"declared_unreachable_mm2", r6(l.declaredUnreachable)},
                        {"real_area_mm2", r6(l.realArea)},
                        {"centroid_mm", vecJson(l.centroid)},
                        {"max_deviation_mm", r6(l.maxDeviation)}});
    dev["leftover_by_setup"] = left;
    j["deviation"] = dev;
    nlohmann::ordered_json counts = nlohmann::ordered_json::object();
    for (int k = 0; k < 7; ++k) counts[findingKindName(static_cast<VerifyFinding::Kind>(k))] = r.findingCounts[k];
    j["finding_counts"] = counts;
    nlohmann::ordered_json fs = nlohmann::ordered_json::array();
    for (const auto& f : r.findings) {
        nlohmann::ordered_json fj;
        fj["kind"] = findingKindName(f.kind);
        fj["setup"] = f.setup;
        fj["program"] = f.program;
        fj["line"] = f.line;
        fj["message"] = f.message;
        if (f.volume > 0) fj["volume_mm3"] = r6(f.volume);
        if (f.hasWhere) fj["where_mm"] = vecJson(f.where);
        fs.push_back(fj);
    }
    j["findings"] = fs;
    j["notes"] = r.notes;
    return j.dump(2) + "\n";
}

void writeVerifyReport(const VerifyInput& input, const VerifyParams& params, const VerifyResult& r,
                       const std::filesystem::path& dir)
{
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) throw core::OutputError(dir, ec.message());
    core::writeFileAtomically(dir / "verify.json", verifyJson(input, params, r));
    core::writeMesh(r.simulated, dir / "simulated.stl");

    Views views{Vec3(input.stockLength / 2, 0, 0), 0.55 * std::max(input.stockLength, input.stockDiameter),
                params.imageSize};
    core::writeFileAtomically(dir / "part.png", encodePng(strip(r.simulated, {}, views)));
    std::vector<Eigen::Vector3f> colours(input.model.vertexCount());
    for (std::size_t v = 0; v < colours.size(); ++v)
        colours[v] = deviationColour(v < r.deviation.size() ? r.deviation[v] : 0.0, params.tolerance);
    core::writeFileAtomically(dir / "deviation.png", encodePng(strip(input.model, colours, views)));
    // The deviation itself, per model vertex (PLY "scalar", mm, > 0 leftover), on the model in
    // the stock frame: for other viewers (CloudCompare, ParaView) and readVerifyReport.
    core::Mesh deviationMesh = input.model;
    deviationMesh.faceAttr = {};
    deviationMesh.vertexAttr = {};
    deviationMesh.vertexAttr.scalar = r.deviation;
    deviationMesh.vertexAttr.scalar.resize(deviationMesh.vertexCount(), 0.0);
    core::writeMesh(deviationMesh, dir / "deviation.ply");
    std::vector<std::pair<Vec3, Eigen::Vector3f>> marks;
    for (const auto& f : r.findings)
        if (f.hasWhere) marks.emplace_back(f.where, kindColour(f.kind));
    if (r.maxGouge > params.maxGouge) marks.emplace_back(r.maxGougeAt, Eigen::Vector3f(0.0f, 0.2f, 0.9f));
    core::writeFileAtomically(dir / "findings.png", encodePng(strip(input.model, {}, views, marks)));

    std::size_t total = 0;
    for (auto c : r.findingCounts) total += c;
    std::string o = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>Fresa verification</title>\n"
                    "<style>body{font-family:sans-serif;margin:2em;max-width:70em;color:#222}"
                    "table{border-collapse:collapse;margin:.5em 0}td,th{border:1px solid #bbb;padding:.25em .6em;text-align:left}"
                    "th{background:#eee}.fail{color:#9b2c2c;font-weight:bold}.pass{color:#276749;font-weight:bold}"
                    "img{max-width:100%;border:1px solid #ccc}.bar{background:#4a7;height:.8em;display:inline-block}</style>"
                    "</head><body>\n<h1>Verification</h1>\n";
    o += r.passed ? "<p class=\"pass\">PASSED</p>\n" : "<p class=\"fail\">FAILED</p>\n";
    o += "<table><tr><th>Model</th><td>" + html(input.modelFile) + "</td></tr>";
    o += "<tr><th>Stock</th><td>cylinder &#216;" + fmt(input.stockDiameter, 2) + " x " + fmt(input.stockLength, 2) +
         " mm, simulated with " + fmt(params.resolution, 3) + " mm tri-dexel rays</td></tr>";
    o += "<tr><th>Programs</th><td>" + std::to_string(r.programs.size()) + " (" + std::to_string(r.moves) +
         " moves)</td></tr>";
    o += "<tr><th>Within &#177;" + fmt(params.tolerance, 3) + " mm</th><td>" + fmt(r.reachableWithinShare, 2) +
         " % of the reachable surface (" + fmt(r.withinShare, 2) + " % of all of it); target &#8805; " +
         fmt(params.minWithinShare, 1) + " %</td></tr>";
    o += "<tr><th>Deepest gouge</th><td>" + fmt(r.maxGouge, 4) + " mm (limit " + fmt(params.maxGouge, 3) + " mm) at " +
         html(placeOf(r.maxGougeAt)) + "</td></tr>";
    o += "<tr><th>Gouged area</th><td>" + fmt(r.gougeArea, 2) + " mm&#178; beyond &#8722;" + fmt(params.tolerance, 3) +
         " mm</td></tr>";
    o += "<tr><th>Leftover area</th><td>" + fmt(r.leftoverArea, 2) + " mm&#178; beyond +" + fmt(params.tolerance, 3) +
         " mm: " + fmt(r.declaredLeftoverArea, 2) + " mm&#178; on the " + fmt(r.declaredUnreachable, 2) +
         " mm&#178; the job declared unreachable, " + fmt(r.realLeftoverArea, 2) + " mm&#178; elsewhere (real misses; " +
         (r.reachByFaces ? "by face" : "by area: the job does not list its unreachable faces") + ")</td></tr>";
    o += "<tr><th>Findings</th><td>" + std::to_string(total) + "</td></tr></table>\n";
    for (const auto& n : r.notes) o += "<p>" + html(n) + "</p>\n";
    o += "<h2>Simulated part</h2><img src=\"part.png\" alt=\"simulated part\">\n";
    o += "<h2>Deviation</h2><p>Green within &#177;" + fmt(params.tolerance, 3) +
         " mm, blue gouge, yellow to red leftover (red at 1 mm).</p><img src=\"deviation.png\" alt=\"deviation map\">\n";
    o += "<h3>Histogram (share of the surface area)</h3><table><tr><th>Deviation mm</th><th>Area mm&#178;</th><th>%</th><th></th></tr>";
    for (std::size_t b = 0; b < r.histogramArea.size(); ++b) {
        const std::string from = b == 0 ? "&#8722;&#8734;" : fmt(r.histogramEdges[b - 1], 3);
        const std::string to = b == r.histogramEdges.size() ? "+&#8734;" : fmt(r.histogramEdges[b], 3);
        const double pct = r.surfaceArea > 0 ? 100 * r.histogramArea[b] / r.surfaceArea : 0.0;
        o += "<tr><td>" + from + " .. " + to + "</td><td>" + fmt(r.histogramArea[b], 2) + "</td><td>" + fmt(pct, 2) +
             "</td><td><span class=\"bar\" style=\"width:" + fmt(3 * pct, 1) + "px\"></span></td></tr>";
    }
    o += "</table>\n<h3>Leftover by setup (nearest milling direction)</h3><table><tr><th>Setup</th><th>Leftover mm&#178;</th>"
         "<th>Declared unreachable mm&#178;</th><th>Real miss mm&#178;</th><th>Max mm</th><th>Where (centroid)</th></tr>";
    for (const auto& l : r.leftover)
        o += "<tr><td>" + std::to_string(l.setup) + " " + html(l.name) + "</td><td>" + fmt(l.area, 2) + "</td><td>" +
             fmt(l.declaredUnreachable, 2) + "</td><td>" + fmt(l.realArea, 2) + "</td><td>" + fmt(l.maxDeviation, 3) +
             "</td><td>" + html(placeOf(l.centroid)) +
             "</td></tr>";
    o += "</table>\n<h2>Findings</h2>\n";
    if (total == 0) o += "<p class=\"pass\">None: no crash, contact, travel, spindle or program finding.</p>\n";
    else {
        o += "<img src=\"findings.png\" alt=\"finding positions\"><p>Squares: red rapid through material, orange cut "
             "above the flutes, purple holder contact, blue spindle off / deepest gouge.</p>\n<table><tr><th>Kind</th>"
             "<th>Program</th><th>Line</th><th>What</th><th>Where</th></tr>";
        for (const auto& f : r.findings)
            o += "<tr><td>" + std::string(findingKindName(f.kind)) + "</td><td>" + html(f.program) + "</td><td>" +
                 std::to_string(f.line) + "</td><td>" + html(f.message) + "</td><td>" +
                 (f.hasWhere ? html(placeOf(f.where)) : "") + "</td></tr>";
        o += "</table>\n";
        for (int k = 0; k < 7; ++k)
            if (r.findingCounts[k] > 0)
                o += "<p>" + std::string(findingKindName(static_cast<VerifyFinding::Kind>(k))) + ": " +
                     std::to_string(r.findingCounts[k]) + " in all</p>\n";
    }
    o += "</body></html>\n";
    core::writeFileAtomically(dir / "report.html", o);
}

} // namespace fresa::cam
