// Fresa — a whole 4-axis job from a plan (see job.hpp).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/job.hpp"

#include "fresa/cam/conflict_order.hpp"

#include "fresa/cam/dexel_stock.hpp"
#include "fresa/cam/drop_cutter.hpp"
#include "fresa/cam/visibility.hpp"
#include "fresa/core/error.hpp"
#include "fresa/gcode/interpreter.hpp"
#include "fresa/gcode/parser.hpp"
#include "fresa/gcode/time_estimate.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

#include "frame_text.hpp"

namespace fresa::cam {

const core::ParamTable<JobParams>& jobParamTable()
{
    static const core::ParamTable<JobParams> table{
        {"material", &JobParams::material, "stock material: sets the feeds and speeds from the tool library",
         machine::knownMaterials()},
        {"roughing-tool", &JobParams::roughingTool, "", 1, 999, "tool number of the roughing flat cutter"},
        {"finishing-tool", &JobParams::finishingTool, "", 1, 999, "tool number of the finishing ball or bull cutter"},
        {"allowance", &JobParams::radialAllowance, "mm", 0.0, 5.0, "stock left by roughing beside the target"},
        {"axial-allowance", &JobParams::axialAllowance, "mm", 0.0, 5.0, "stock left by roughing above the target"},
        {"clearance", &JobParams::clearance, "mm", 1.0, 50.0,
         "safe height above the stock radius; every A rotation happens there"},
        {"grid-cell", &JobParams::gridCell, "mm", 0.05, 2.0, "cell of the roughing and rest-stock grids"},
        {"rest-resolution", &JobParams::restResolution, "mm", 0.05, 2.0,
         "cell of the tri-dexel simulation that makes each roughing rest-aware"},
        {"overlap", &JobParams::overlap, "mm", 0.0, 10.0, "how far a chart's finishing reaches beyond the chart"},
        {"rotary-finishing", &JobParams::rotaryFinishing,
         "finish the side zone with one continuous rotary spiral (A turning while X steps, G93 feeds) instead of a "
         "raster per side setup"},
        {"plunge-ratio", &JobParams::plungeRatio, "", 0.05, 1.0, "ramp and plunge feed as a fraction of the cutting feed"},
        {"library-cutting", &JobParams::libraryCutting,
         "use the tool library's stepdown and stepover for the material (off: the roughing flags)"},
        {"end-setups", &JobParams::endSetups, "mill the two ends after unclamping (seed A.3.5)"},
        {"bottom-first", &JobParams::bottomFirst, "mill the bottom end first; the top then stands in the mold"}};
    return table;
}

std::vector<core::ParamInfo> jobParameterInfos()
{
    std::vector<core::ParamInfo> out = jobParamTable().infos();
    for (auto& i : roughingParamTable().infos()) out.push_back(i);
    for (auto& i : finishingParamTable().infos()) out.push_back(i);
    for (auto& i : rotaryParamTable().infos()) out.push_back(i);
    return out;
}

bool setJobParameter(JobParams& params, const std::string& name, const std::string& value)
{
    if (jobParamTable().contains(name)) {
        jobParamTable().set(params, name, value);
        return true;
    }
    if (roughingParamTable().contains(name)) {
        roughingParamTable().set(params.roughing, name, value);
        params.libraryCutting = params.libraryCutting && name != "stepdown" && name != "rough-stepover";
        return true;
    }
    if (finishingParamTable().contains(name)) {
        finishingParamTable().set(params.finishing, name, value);
        return true;
    }
    if (rotaryParamTable().contains(name)) {
        rotaryParamTable().set(params.rotary, name, value);
        return true;
    }
    return false;
}

std::map<std::string, std::string> jobParameterValues(const JobParams& params)
{
    std::map<std::string, std::string> out;
    for (const auto& e : jobParamTable().entries()) out[e.info.name] = jobParamTable().get(params, e);
    for (const auto& e : roughingParamTable().entries()) out[e.info.name] = roughingParamTable().get(params.roughing, e);
    for (const auto& e : finishingParamTable().entries()) out[e.info.name] = finishingParamTable().get(params.finishing, e);
    for (const auto& e : rotaryParamTable().entries()) out[e.info.name] = rotaryParamTable().get(params.rotary, e);
    return out;
}

gcode::PostOptions postOptionsFor(const machine::MachineProfile& machine, gcode::Dialect)
{
    gcode::PostOptions o;
    o.toolChangeSupported = machine.controllerToolChange;
    // Moves that turn A while cutting (rotary finishing) get their duration as G93 inverse
    // time: GRBL 1.1, grblHAL and LinuxCNC document G93, and so does UCCNC (Mach3-like);
    // a feed per minute would mean something different to each controller for a move
    // that mixes mm and degrees. Programs without such moves are unchanged.
    o.inverseTime = true;
    return o;
}

namespace {

using core::Vec3;
using Clock = std::chrono::steady_clock;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kDeg = std::numbers::pi / 180.0;

double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

std::string fmt(double v, int decimals = 1) { return detail::roundedText(v, decimals); }
using detail::rotX;

/// A closed cylinder along X from x0 to x1 (a slab of stock kept out of a setup's reach).
void addCylinder(core::Mesh& m, double x0, double x1, double radius, int segments)
{
    const auto base = static_cast<core::Index>(m.vertexCount());
    for (int k = 0; k < segments; ++k) {
        const double t = 2 * std::numbers::pi * k / segments;
        m.addVertex({x0, radius * std::cos(t), radius * std::sin(t)});
        m.addVertex({x1, radius * std::cos(t), radius * std::sin(t)});
    }
    const core::Index c0 = m.addVertex({x0, 0, 0}), c1 = m.addVertex({x1, 0, 0});
    for (int k = 0; k < segments; ++k) {
        const auto a0 = base + 2 * k, a1 = a0 + 1;
        const auto b0 = base + 2 * ((k + 1) % segments), b1 = b0 + 1;
        m.addTriangle(a0, b0, b1);
        m.addTriangle(a0, b1, a1);
        m.addTriangle(c0, b0, a0);
        m.addTriangle(c1, a1, b1);
    }
}

/// The faces of the charts of `kind` extruded along X to the plane x = `to`: the faces,
/// their copies on the plane, and a wall along every edge of the region's border. A
/// triangle soup: the drop-cutter needs only the surfaces.
void addPrism(core::Mesh& out, const core::Mesh& m, const std::vector<int>& faceChart,
              const std::vector<JobPlan::ChartInfo>& charts, JobPlan::ChartInfo::Kind kind, double to)
{
    std::map<std::pair<core::Index, core::Index>, int> edges;
    std::vector<std::size_t> faces;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        if (charts[static_cast<std::size_t>(faceChart[f])].kind != kind) continue;
        faces.push_back(f);
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            ++edges[{std::min(a, b), std::max(a, b)}];
        }
    }
    auto add = [&](const core::Vec3& p) { return out.addVertex(p); };
    auto flat = [&](core::Vec3 p) { p.x() = to; return p; };
    for (std::size_t f : faces) {
        const auto idx = m.face(f);
        for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
            const core::Vec3 &a = m.vertices[idx[0]], &b = m.vertices[idx[k]], &c = m.vertices[idx[k + 1]];
            out.addTriangle(add(flat(a)), add(flat(b)), add(flat(c)));
        }
    }
    for (const auto& [e, count] : edges) {
        if (count != 1) continue;  // inside the region
        const core::Vec3 &a = m.vertices[e.first], &b = m.vertices[e.second];
        const core::Index i = add(a), j = add(b), k = add(flat(b)), l = add(flat(a));
        out.addTriangle(i, j, k);
        out.addTriangle(i, k, l);
    }
}

core::Mesh transformed(const core::Mesh& m, const Frame& f)
{
    core::Mesh out = m;
    for (auto& v : out.vertices) v = f.apply(v);
    return out;
}

/// Everything fixed for the whole job.
struct Context {
    const JobPlan& plan;
    const JobParams& params;
    const machine::MachineProfile& machine;
    Eigen::Matrix3d R;      // model -> stock rotation
    double L = 0, Rs = 0;   // stock length and radius
    core::Mesh stockModel;  // the model in the stock frame
    std::vector<Vec3> centroid, normal;  // per face, stock frame (unit normal, zero if degenerate)
    std::vector<double> area;
    double xb = 0, xt = 0;  // bottom slab [0, xb], top slab [xt, L]
    const machine::Tool* rough = nullptr;
    const machine::Tool* finish = nullptr;
    double roughRpm = 0, roughFeed = 0, roughPlunge = 0;
    double finishRpm = 0, finishFeed = 0, finishPlunge = 0;
    RoughingParams roughing;
    std::vector<std::string> warnings;
};

Cutter cutterOf(const machine::Tool& t)
{
    switch (t.type) {
    case machine::ToolType::Flat: return flatCutter(t.diameter);
    case machine::ToolType::Ball: return ballCutter(t.diameter);
    case machine::ToolType::Bull: return bullCutter(t.diameter, t.cornerRadius);
    }
    return flatCutter(t.diameter);
}

SimCutter simCutterOf(const machine::Tool& t)
{
    const Cutter c = cutterOf(t);
    return SimCutter{c.shape, c.diameter, c.cornerRadius, t.fluteLength, t.shankDiameter};
}

/// Feeds and speeds of one tool in the material, clamped to the machine with a warning.
void cuttingOf(const machine::Tool& tool, const JobParams& p, const machine::MachineProfile& m, double& rpm,
               double& feed, double& plunge, std::vector<std::string>& warnings)
{
    const machine::CuttingData* data = tool.cuttingFor(p.material);
    if (!data)
        throw core::InputError("tool " + std::to_string(tool.id) + " (" + tool.name + ") has no cutting data for " +
                               p.material + "; add it to the tool library or choose another --material");
    rpm = data->rpm;
    if (rpm > m.spindle.maxRpm || rpm < m.spindle.minRpm) {
        const double c = std::clamp(rpm, m.spindle.minRpm, m.spindle.maxRpm);
        warnings.push_back("tool " + std::to_string(tool.id) + ": " + fmt(rpm, 0) + " rpm is outside the spindle's " +
                           fmt(m.spindle.minRpm, 0) + "-" + fmt(m.spindle.maxRpm, 0) + " rpm; using " + fmt(c, 0) +
                           " rpm (the chip load changes accordingly)");
        rpm = c;
    }
    feed = rpm * tool.flutes * data->chipLoad;
    const double maxXY = std::min(m.x.maxFeed, m.y.maxFeed);
    if (feed > maxXY) {
        warnings.push_back("tool " + std::to_string(tool.id) + ": feed " + fmt(feed, 0) + " mm/min is above the machine's " +
                           fmt(maxXY, 0) + " mm/min; clamped");
        feed = maxXY;
    }
    plunge = feed * p.plungeRatio;
    if (plunge > m.z.maxFeed) {
        warnings.push_back("tool " + std::to_string(tool.id) + ": plunge feed clamped to the Z axis' " +
                           fmt(m.z.maxFeed, 0) + " mm/min");
        plunge = m.z.maxFeed;
    }
}

const machine::Tool& requireTool(const machine::ToolLibrary& tools, int id, const char* role)
{
    const machine::Tool* t = tools.find(id);
    if (!t) throw core::InputError(std::string("the ") + role + " tool T" + std::to_string(id) + " is not in the tool library");
    return *t;
}

/// One planned setup before its toolpaths exist.
struct SetupPlan {
    Setup::Kind kind = Setup::Kind::Side;
    double aDeg = 0;
    std::vector<int> charts;
    std::vector<std::uint32_t> faces;  // faces finished here
    Frame frame;
    bool top = false;                  // end setups: the top end
};

/// Rest material top per grid cell in a setup's work frame: the first tri-dexel material
/// met going down each column (step `step`, refined by bisection to step / 64). Material
/// thinner than `step` along the column can be missed at its very top: callers pass the
/// tri-dexel cell itself (a coarser march missed slivers that a rapid then met).
HeightGrid restTop(const DexelStock& stock, const Frame& frame, double x0, double y0, double cell, int nx, int ny,
                   double zHigh, double zLow, double step)
{
    HeightGrid g{x0, y0, cell, nx, ny, std::vector<double>(static_cast<std::size_t>(nx) * ny, -kInf)};
    tbb::parallel_for(0, ny, [&](int j) {
        for (int i = 0; i < nx; ++i) {
            const double x = x0 + i * cell, y = y0 + j * cell;
            auto mat = [&](double z) { return stock.isMaterial(frame.inverse(Vec3(x, y, z))); };
            for (double z = zHigh; z >= zLow; z -= step) {
                if (!mat(z)) continue;
                double hi = z + step, lo = z;  // air at hi (or above the stock), material at lo
                for (int k = 0; k < 6; ++k) {
                    const double mid = (hi + lo) / 2;
                    (mat(mid) ? lo : hi) = mid;
                }
                g.z[static_cast<std::size_t>(j) * nx + i] = hi;
                break;
            }
        }
    });
    return g;
}

/// Faces projected on the work XY plane, rasterised (cell centres inside a face) and
/// dilated by `grow`, with the lowest surface height around each cell (GridMask::low); also
/// their area-weighted covariance for the raster angle.
GridMask faceMask(const core::Mesh& work, const std::vector<std::uint32_t>& faces, double x0, double y0, double cell,
                  int nx, int ny, double grow, double xMin, double xMax, double cov[3])
{
    const std::size_t n = static_cast<std::size_t>(nx) * ny;
    GridMask m{x0, y0, cell, nx, ny, std::vector<std::uint8_t>(n, 0), std::vector<float>(n, std::numeric_limits<float>::infinity())};
    double sw = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
    auto mark = [&](int i, int j, double z) {
        if (i < 0 || j < 0 || i >= nx || j >= ny) return;
        const std::size_t c = static_cast<std::size_t>(j) * nx + i;
        m.on[c] = 1;
        m.low[c] = std::min(m.low[c], static_cast<float>(z));
    };
    for (std::uint32_t f : faces) {
        const auto idx = work.face(f);
        if (idx.size() < 3) continue;
        for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
            const Vec3 &a = work.vertices[idx[0]], &b = work.vertices[idx[k]], &c = work.vertices[idx[k + 1]];
            const double det = (b - a).x() * (c - a).y() - (b - a).y() * (c - a).x();
            const double ar = 0.5 * std::abs(det);
            const Vec3 g = (a + b + c) / 3;
            sw += ar; sx += ar * g.x(); sy += ar * g.y();
            sxx += ar * g.x() * g.x(); sxy += ar * g.x() * g.y(); syy += ar * g.y() * g.y();
            for (const Vec3* v : {&a, &b, &c})
                mark(static_cast<int>(std::floor((v->x() - x0) / cell + 0.5)),
                     static_cast<int>(std::floor((v->y() - y0) / cell + 0.5)), v->z());
            if (ar <= 0) continue;
            const int i0 = static_cast<int>(std::floor((std::min({a.x(), b.x(), c.x()}) - x0) / cell));
            const int i1 = static_cast<int>(std::ceil((std::max({a.x(), b.x(), c.x()}) - x0) / cell));
            const int j0 = static_cast<int>(std::floor((std::min({a.y(), b.y(), c.y()}) - y0) / cell));
            const int j1 = static_cast<int>(std::ceil((std::max({a.y(), b.y(), c.y()}) - y0) / cell));
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) {
                    const double px = x0 + i * cell, py = y0 + j * cell;
                    // Barycentric coordinates of the cell centre.
                    const double l1 = ((px - a.x()) * (c - a).y() - (py - a.y()) * (c - a).x()) / det;
                    const double l2 = ((b - a).x() * (py - a.y()) - (b - a).y() * (px - a.x())) / det;
                    const double l0 = 1 - l1 - l2;
                    if (l0 < 0 || l1 < 0 || l2 < 0) continue;
                    mark(i, j, l0 * a.z() + l1 * b.z() + l2 * c.z());
                }
        }
    }
    if (sw > 0) {
        const double mx = sx / sw, my = sy / sw;
        cov[0] = sxx / sw - mx * mx;
        cov[1] = sxy / sw - mx * my;
        cov[2] = syy / sw - my * my;
    }
    // Dilate by `grow` (a disc), carrying the lowest height; then clip to the X range.
    if (grow > 0) {
        const int r = static_cast<int>(std::ceil(grow / cell));
        std::vector<std::uint8_t> on = m.on;
        std::vector<float> low = m.low;
        for (int j = 0; j < ny; ++j)
            for (int i = 0; i < nx; ++i) {
                const std::size_t src = static_cast<std::size_t>(j) * nx + i;
                if (!m.on[src]) continue;
                for (int dj = -r; dj <= r; ++dj)
                    for (int di = -r; di <= r; ++di) {
                        if ((di * di + dj * dj) * cell * cell > grow * grow + 1e-12) continue;
                        const int ii = i + di, jj = j + dj;
                        if (ii < 0 || jj < 0 || ii >= nx || jj >= ny) continue;
                        const std::size_t dst = static_cast<std::size_t>(jj) * nx + ii;
                        on[dst] = 1;
                        low[dst] = std::min(low[dst], m.low[src]);
                    }
            }
        m.on.swap(on);
        m.low.swap(low);
    }
    for (int j = 0; j < ny; ++j)
        for (int i = 0; i < nx; ++i) {
            const double x = x0 + i * cell;
            if (x < xMin || x > xMax) m.on[static_cast<std::size_t>(j) * nx + i] = 0;
        }
    return m;
}

/// The parts of a tool above its cutter that are wider than it, as drop-cutter parts
/// (FinishingInput::ToolPart): the shank from the flute length up, the holder from the
/// stick-out up, widened by `allowance`. They keep the tool off the target; the material
/// really left above it is handled by holderAwareFloor and FinishingInput::minTip.
std::vector<FinishingInput::ToolPart> toolParts(const machine::Tool& t, double allowance)
{
    std::vector<FinishingInput::ToolPart> parts;
    if (t.shankDiameter > t.diameter + 1e-9) parts.push_back({flatCutter(t.shankDiameter + 2 * allowance), t.fluteLength});
    if (t.holderDiameter > std::max(t.diameter, t.shankDiameter) + 1e-9)
        parts.push_back({flatCutter(t.holderDiameter + 2 * allowance), t.stickout});
    return parts;
}

/// Diameter and height above the tip of the tool's parts wider than its cutter (the shank
/// from the flute length up, the holder from the stick-out up), for toolClearanceFloor.
/// The material they are checked against is known on a grid of `cell` (its top at cell
/// centres, from a tri-dexel of about that cell): each part is widened by a cell on every
/// side and lowered by a cell, so what lies between the samples is cleared too (fresa
/// verify at finer cells found slivers touched without this margin). `holderCells` cells
/// for the holder and `shankCells` for the shank instead: the finishing looks its
/// clearance up at the tip's nearest cell, so the tip may be half a cell diagonal
/// (cell / sqrt 2) from the centre it was computed for, and material half a cell diagonal
/// beyond a sampled centre is not seen (fresa verify of the kitten at 0.1 mm found the
/// 19 mm holder's rim grazing walls, up to 0.26 mm^3 a move, with one cell; and at 0.2 mm
/// the 3 mm shank grazing the roughing's walls, 0.016 mm^3, with one cell for the shank).
std::vector<std::pair<double, double>> widerParts(const machine::Tool& t, double cell, double holderCells = 1.0,
                                                  double shankCells = 1.0)
{
    std::vector<std::pair<double, double>> parts;
    if (t.shankDiameter > t.diameter + 1e-9)
        parts.emplace_back(t.shankDiameter + 2 * shankCells * cell, std::max(0.0, t.fluteLength - cell));
    const double h = holderCells * cell;
    if (t.holderDiameter > std::max(t.diameter, t.shankDiameter) + 1e-9)
        parts.emplace_back(t.holderDiameter + 2 * h, std::max(0.0, t.stickout - h));
    return parts;
}

/// The roughing floor raised so that the shank and holder clear the material the roughing
/// cannot remove: where no cutter position within the radius may go lower (a gap narrower
/// than the cutter, the target, the kept slabs), the material stays up to that height plus
/// one stepdown (the steps z-level leaves); the holder and shank must pass above it.
void holderAwareFloor(HeightGrid& floor, const HeightGrid& top, const machine::Tool& t, double stepdown)
{
    const auto parts = widerParts(t, floor.cell);
    if (parts.empty()) return;
    // Raising the floor leaves more material, which may raise the floor a holder radius
    // further out, and so on: repeat to the fixed point (two passes left the holder on
    // material two holder radii away from the kitten's flanks; fresa verify found it).
    for (int pass = 0; pass < 64; ++pass) {
        HeightGrid rest = minFilter(floor, t.diameter / 2);
        for (std::size_t i = 0; i < rest.z.size(); ++i) rest.z[i] = std::min(top.z[i], rest.z[i] + stepdown);
        const HeightGrid limit = toolClearanceFloor(rest, parts);
        bool raised = false;
        for (std::size_t i = 0; i < floor.z.size(); ++i)
            if (limit.z[i] > floor.z[i]) {
                floor.z[i] = limit.z[i];
                raised = true;
            }
        if (!raised) break;
    }
}

/// Appends a toolpath to the program: rapids as G0, cuts and links at `feed`, ramps at
/// `plunge`. No rapid may meet material (issue 4, "Links and safety"): against `before`
/// (the material before the operation, an upper bound of what is there), dilated by the
/// cutter radius plus a margin, a rapid that goes down is a rapid only to 1 mm above the
/// material under it and a plunge-feed move below; any other rapid that would pass through
/// material is fed instead.
void emitPath(gcode::ProgramBuilder& b, const Toolpath& path, double feed, double plunge, const HeightGrid& before,
              double cutterRadius)
{
    const HeightGrid top = before.nx > 0 ? maxFilter(before, cutterRadius + before.cell) : HeightGrid{};
    auto topAt = [&](double x, double y) {
        if (top.nx <= 0) return -kInf;
        const int i = static_cast<int>(std::floor((x - top.x0) / top.cell + 0.5));
        const int j = static_cast<int>(std::floor((y - top.y0) / top.cell + 0.5));
        if (i < 0 || j < 0 || i >= top.nx || j >= top.ny) return -kInf;
        return top.z[static_cast<std::size_t>(j) * top.nx + i];
    };
    Vec3 cur = Vec3::Constant(std::numeric_limits<double>::quiet_NaN());
    double curA = std::numeric_limits<double>::quiet_NaN();
    for (const ToolpathMove& m : path.moves) {
        const bool turns = std::isfinite(m.a);
        const gcode::AxisTargets t{m.to.x(), m.to.y(), m.to.z(), turns ? std::optional<double>(m.a) : std::nullopt};
        if (turns && m.kind == MoveKind::Cut && cur.allFinite() && std::isfinite(curA)) {
            // A turns while cutting: the move's duration from the tip's path over the part
            // (the chord in the stock frame, where the part stands still), as G93.
            const Vec3 p0 = rotX(-curA) * cur, p1 = rotX(-m.a) * m.to;
            b.feedInverseTime(t, std::max((p1 - p0).norm(), 1e-4) / feed);
            cur = m.to;
            curA = m.a;
            continue;
        }
        switch (m.kind) {
        case MoveKind::Rapid: {
            if (!cur.allFinite() || top.nx <= 0) {
                b.rapid(t);
                break;
            }
            const double xy = (m.to - cur).head<2>().norm();
            if (xy < 1e-9 && m.to.z() < cur.z()) {  // straight down
                const double safe = topAt(m.to.x(), m.to.y()) + 1.0;
                if (m.to.z() >= safe) b.rapid(t);
                else {
                    if (cur.z() > safe) b.rapid({std::nullopt, std::nullopt, safe, std::nullopt});
                    b.feed(t, plunge);
                }
                break;
            }
            bool clear = true;
            const int n = std::max(1, static_cast<int>(std::ceil((m.to - cur).norm() / top.cell)));
            for (int k = 0; k <= n && clear; ++k) {
                const Vec3 p = cur + (m.to - cur) * (double(k) / n);
                clear = p.z() > topAt(p.x(), p.y()) + 0.5;
            }
            if (clear) b.rapid(t);
            else b.feed(t, feed);
            break;
        }
        case MoveKind::Cut:
        case MoveKind::Link: b.feed(t, feed); break;
        case MoveKind::Ramp: b.feed(t, plunge); break;
        }
        cur = m.to;
        if (turns) curA = m.a;
    }
}

/// Holder and shank clearance against the material before the operation (issue 4, "Links
/// and safety"): at every move end and every 1 mm along cuts, the holder (from the tool's
/// stick-out up) and the shank above the flutes must stay above the material within their
/// radii. Returns the number of colliding positions and the first one.
std::string holderCheck(const Toolpath& path, const HeightGrid& top, const machine::Tool& tool, const std::string& op)
{
    if (top.nx <= 0) return {};
    // The highest material under the holder's and the shank's footprints, per position. The
    // grid knows the material at cell centres: a footprint one cell narrower counts only
    // the cells it surely covers (the planning kept the exact footprints off the part; this
    // check is for material the simulation shows and the planning could not know).
    const HeightGrid holderTop = maxFilter(top, std::max(0.0, tool.holderDiameter / 2 - top.cell));
    const bool wideShank = tool.shankDiameter > tool.diameter + 1e-9;
    const HeightGrid shankTop = wideShank ? maxFilter(top, std::max(0.0, tool.shankDiameter / 2 - top.cell)) : HeightGrid{};
    auto at = [&](const HeightGrid& g, const Vec3& p) {
        const int i = static_cast<int>(std::floor((p.x() - g.x0) / g.cell + 0.5));
        const int j = static_cast<int>(std::floor((p.y() - g.y0) / g.cell + 0.5));
        if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) return -kInf;
        return g.z[static_cast<std::size_t>(j) * g.nx + i];
    };
    std::size_t holderHits = 0, shankHits = 0;
    Vec3 holderFirst = Vec3::Zero(), shankFirst = Vec3::Zero();
    auto check = [&](const Vec3& p) {
        if (at(holderTop, p) > p.z() + tool.stickout) {
            if (holderHits++ == 0) holderFirst = p;
        }
        if (wideShank && at(shankTop, p) > p.z() + tool.fluteLength) {
            if (shankHits++ == 0) shankFirst = p;
        }
    };
    for (std::size_t i = 0; i < path.moves.size(); ++i) {
        const Vec3& b = path.moves[i].to;
        if (i > 0 && path.moves[i].kind != MoveKind::Rapid) {
            const Vec3& a = path.moves[i - 1].to;
            const int n = static_cast<int>((b - a).norm());
            for (int k = 1; k <= n; ++k) check(a + (b - a) * (double(k) / (n + 1)));
        }
        check(b);
    }
    std::string out;
    auto where = [](const Vec3& p) { return "X" + fmt(p.x(), 2) + " Y" + fmt(p.y(), 2) + " Z" + fmt(p.z(), 2); };
    if (holderHits > 0)
        out += op + ": the holder of " + tool.name + " meets the stock at " + std::to_string(holderHits) +
               " positions, first at " + where(holderFirst) + " (work coordinates): check before running, or use a longer stick-out";
    if (shankHits > 0)
        out += std::string(out.empty() ? "" : "; ") + op + ": the shank of " + tool.name + " rubs material left above its " +
               fmt(tool.fluteLength) + " mm flutes at " + std::to_string(shankHits) + " positions, first at " + where(shankFirst) +
               " (roughing steps on steep walls; a smaller stepdown or a longer-fluted cutter avoids it)";
    return out;
}

/// Program run time by the motion planner, on the program's own text read back.
double estimateSeconds(const gcode::Program& program, const machine::MachineProfile& m)
{
    const std::string text = gcode::post(program, gcode::Dialect::LinuxCnc, {});
    const gcode::ParseResult parsed = gcode::parse(text, "estimate");
    const gcode::InterpretResult moves = gcode::interpret(parsed, {});
    return gcode::estimateTime(moves.moves, machine::motionLimits(m)).totalSeconds;
}

} // namespace

Job runJob(const JobPlan& plan, const JobParams& params, const machine::MachineProfile& machine,
           const machine::ToolLibrary& tools, core::Progress& progress)
{
    const auto tStart = Clock::now();
    jobParamTable().validate(params, "job");
    roughingParamTable().validate(params.roughing, "roughing");
    finishingParamTable().validate(params.finishing, "finishing");
    rotaryParamTable().validate(params.rotary, "rotary finishing");
    validateStock(plan.stock);
    plan.model.validate("job model");
    if (plan.faceChart.size() != plan.model.faceCount())
        throw core::InputError("job: the plan's chart labels (" + std::to_string(plan.faceChart.size()) +
                               ") do not match its model (" + std::to_string(plan.model.faceCount()) + " faces)");

    Context ctx{plan, params, machine, {}, plan.stock.length, plan.stock.diameter / 2, {}, {}, {}, {}, 0, 0,
                nullptr, nullptr, 0, 0, 0, 0, 0, 0, params.roughing, {}};
    Job job;
    job.machine = machine.name;
    job.material = params.material;

    // The machine: does the stock fit the rotary axis, do the tools fit under the spindle?
    if (ctx.Rs >= machine.a.centreHeight)
        throw core::InputError("stock Ø" + fmt(plan.stock.diameter) + " mm does not fit the rotary axis of " + machine.name +
                               ": its radius must stay below the axis height above the table (" +
                               fmt(machine.a.centreHeight) + " mm)");
    if (ctx.L > machine.x.travel)
        throw core::InputError("stock length " + fmt(ctx.L) + " mm exceeds the X travel of " + machine.name + " (" +
                               fmt(machine.x.travel) + " mm)");
    const double clearZ = ctx.Rs + params.clearance;
    if (machine.a.centreHeight + clearZ > machine.z.travel)
        throw core::InputError("the clearance height (stock radius " + fmt(ctx.Rs) + " + " + fmt(params.clearance) +
                               " mm above the rotary axis at " + fmt(machine.a.centreHeight) + " mm) is above the Z travel of " +
                               machine.name + " (" + fmt(machine.z.travel) + " mm)");
    const machine::Tool& rough = requireTool(tools, params.roughingTool, "roughing");
    const machine::Tool& finish = requireTool(tools, params.finishingTool, "finishing");
    // Machine Z is the tool tip's height above the table (profile.hpp): the tip must rise to
    // the clearance (checked above), and a tool whose stick-out and holder are longer than the
    // whole Z travel cannot be lifted clear of the table with any stock.
    for (const machine::Tool* t : {&rough, &finish}) {
        const double length = t->stickout + t->holderLength;
        if (length > machine.z.travel)
            throw core::InputError("tool " + std::to_string(t->id) + " (" + t->name + ") is too long for " + machine.name +
                                   ": its stick-out and holder (" + fmt(length) + " mm) exceed the " + fmt(machine.z.travel) +
                                   " mm Z travel");
    }
    if (rough.type != machine::ToolType::Flat)
        ctx.warnings.push_back("the roughing tool T" + std::to_string(rough.id) + " is not a flat cutter; roughing treats it as one of its diameter");
    ctx.rough = &rough;
    ctx.finish = &finish;
    cuttingOf(rough, params, machine, ctx.roughRpm, ctx.roughFeed, ctx.roughPlunge, ctx.warnings);
    cuttingOf(finish, params, machine, ctx.finishRpm, ctx.finishFeed, ctx.finishPlunge, ctx.warnings);
    if (params.libraryCutting) {
        const machine::CuttingData* d = rough.cuttingFor(params.material);
        ctx.roughing.stepdown = d->stepdown;
        ctx.roughing.stepover = d->stepover;
    }
    if (ctx.roughing.stepdown > rough.fluteLength)
        throw core::UsageError("--stepdown " + fmt(ctx.roughing.stepdown, 3) + " mm is deeper than the flutes of T" +
                               std::to_string(rough.id) + " (" + fmt(rough.fluteLength, 3) + " mm)");

    // The two operations of every setup, with the tools' cutting data.
    auto roughingOp = [&](std::string name, Toolpath path) {
        Operation o;
        o.name = std::move(name);
        o.tool = rough;
        o.rpm = ctx.roughRpm;
        o.feed = ctx.roughFeed;
        o.plungeFeed = ctx.roughPlunge;
        o.path = std::move(path);
        o.stepover = ctx.roughing.stepover * rough.diameter;
        return o;
    };
    // Z-level roughing of `ri` (its stock top and floor set) with the roughing tool, into
    // [from, 0.5] of `sub`; its warnings go to the operation's notes and to `warnings`.
    auto roughIn = [&](RoughingInput& ri, double clearanceZ, core::Progress& sub, double from, std::string name,
                       std::vector<std::string>& warnings) {
        ri.toolDiameter = rough.diameter;
        ri.clearanceZ = clearanceZ;
        // Z-level clearing engages one stepdown of the flutes (stepdown <= flute length is
        // checked above) and clears each level before the next, so what limits the depth is
        // the shank and holder: the floor keeps them off the target and the slabs
        // (toolParts); the material they meet otherwise is checked after (holderCheck).
        ri.fluteLength = 4 * ctx.Rs + ctx.L;
        RoughingResult rr;
        {
            core::SubProgress rsub(sub, from, 0.5);
            rr = runRoughing(ri, ctx.roughing, rsub);
        }
        Operation o = roughingOp(std::move(name), std::move(rr.path));
        o.notes = rr.warnings;
        for (const auto& w : rr.warnings) warnings.push_back(w);
        return o;
    };
    auto finishingOp = [&](std::string name, FinishingResult result) {
        Operation o;
        o.name = std::move(name);
        o.tool = finish;
        o.rpm = ctx.finishRpm;
        o.feed = ctx.finishFeed;
        o.plungeFeed = ctx.finishPlunge;
        o.path = std::move(result.path);
        o.stepover = result.stepover;
        return o;
    };

    // The finishing raster of a region, with the job's wall depth, into [from, 1] of `sub`.
    auto finishRegion = [&](FinishingInput& fi, double clearanceZ, const std::array<double, 3>& cov, core::Progress& sub,
                            double from) {
        fi.wallDepth = std::max(params.overlap, params.gridCell);
        fi.clearanceZ = clearanceZ;
        fi.covXX = cov[0];
        fi.covXY = cov[1];
        fi.covYY = cov[2];
        core::SubProgress fsub(sub, from, 1.0);
        FinishingResult fr = runFinishing(fi, params.finishing, fsub);
        job.dropSamples += fr.samples;
        return fr;
    };

    // The stock frame (job.hpp).
    {
        const Vec3 a = plan.axis.normalized();
        const Vec3 u = referencePerpendicular(a);
        ctx.R.row(0) = a.transpose();
        ctx.R.row(1) = u.transpose();
        ctx.R.row(2) = a.cross(u).transpose();
        ctx.stockModel = plan.model;
        for (auto& v : ctx.stockModel.vertices) v = ctx.R * (v - plan.stockCentre) + Vec3(ctx.L / 2, 0, 0);
    }
    job.modelToStock = ctx.R;
    job.modelCentre = plan.stockCentre;
    const std::size_t F = ctx.stockModel.faceCount();
    ctx.centroid.resize(F);
    ctx.normal.resize(F);
    ctx.area.resize(F);
    double xMinModel = kInf, xMaxModel = -kInf;
    for (const auto& v : ctx.stockModel.vertices) {
        xMinModel = std::min(xMinModel, v.x());
        xMaxModel = std::max(xMaxModel, v.x());
    }
    if (xMinModel < -1e-6 || xMaxModel > ctx.L + 1e-6)
        throw core::InputError("the plan's model does not fit its stock along the axis (x from " + fmt(xMinModel, 2) + " to " +
                               fmt(xMaxModel, 2) + " mm, stock length " + fmt(ctx.L) + " mm): the plan is not for this model");
    for (std::size_t f = 0; f < F; ++f) {
        const auto idx = ctx.stockModel.face(f);
        Vec3 c = Vec3::Zero();
        for (auto i : idx) c += ctx.stockModel.vertices[i];
        ctx.centroid[f] = c / static_cast<double>(idx.size());
        const Vec3 va = ctx.stockModel.faceVectorArea(f);
        // Newell's sum is twice the area (mesh.hpp): the job's areas (conflict matrix,
        // unreachable_area_mm2) are in mm^2.
        const double twice = va.norm();
        ctx.area[f] = 0.5 * twice;
        ctx.normal[f] = twice > 0 ? Vec3(va / twice) : Vec3::Zero();
    }
    // Slabs: the ends stay clamped while the sides are milled (seed Fig. A.3a).
    ctx.xb = xMinModel;
    ctx.xt = xMaxModel;
    {
        double xb = -kInf, xt = kInf;
        for (std::size_t f = 0; f < F; ++f) {
            const auto kind = plan.charts[static_cast<std::size_t>(plan.faceChart[f])].kind;
            for (auto i : ctx.stockModel.face(f)) {
                const double x = ctx.stockModel.vertices[i].x();
                if (kind == JobPlan::ChartInfo::Kind::Bottom) xb = std::max(xb, x);
                if (kind == JobPlan::ChartInfo::Kind::Top) xt = std::min(xt, x);
            }
        }
        if (xb > -kInf) ctx.xb = xb;
        if (xt < kInf) ctx.xt = xt;
        if (!(ctx.xb < ctx.xt))
            throw core::InputError("the plan's top and bottom regions overlap along the axis (bottom up to x = " + fmt(ctx.xb, 2) +
                                   " mm, top from x = " + fmt(ctx.xt, 2) + " mm): the sides cannot be milled with both ends clamped");
    }
    const double slabRadius = ctx.Rs + 0.5;

    // Side setups: side charts grouped by milling direction.
    std::vector<SetupPlan> sides;
    {
        std::map<std::pair<long long, long long>, std::size_t> byDir;
        for (const auto& c : plan.charts) {
            if (c.kind != JobPlan::ChartInfo::Kind::Side) continue;
            const Vec3 d = ctx.R * c.travel;
            const Vec3 e = -d;
            double a = 90.0 - std::atan2(e.z(), e.y()) / kDeg;  // Rx(A) e = +Z
            a = std::fmod(a, 360.0);
            if (a < 0) a += 360.0;
            a = std::round(a * 1e6) / 1e6;
            if (a >= 360.0) a -= 360.0;
            const auto key = std::make_pair(std::llround(d.y() * 1e9), std::llround(d.z() * 1e9));
            auto it = byDir.find(key);
            if (it == byDir.end()) {
                SetupPlan s;
                s.kind = Setup::Kind::Side;
                s.aDeg = a;
                s.frame.rotation = rotX(a);
                it = byDir.emplace(key, sides.size()).first;
                sides.push_back(std::move(s));
            }
            sides[it->second].charts.push_back(c.id);
        }
        for (std::size_t f = 0; f < F; ++f) {
            const auto& c = plan.charts[static_cast<std::size_t>(plan.faceChart[f])];
            if (c.kind != JobPlan::ChartInfo::Kind::Side) continue;
            for (auto& s : sides)
                if (std::find(s.charts.begin(), s.charts.end(), c.id) != s.charts.end()) s.faces.push_back(static_cast<std::uint32_t>(f));
        }
    }
    progress.report(0.02, "job setups");

    // Keep-out mesh for the side setups: the model, the stock beyond its ends (where the
    // chuck and the tail-stock hold it), and the material over the top and bottom regions
    // between them (each region's faces extruded along the axis to the model's end): the
    // ends are milled after unclamping and hold the part meanwhile (seed A.3.2, Fig. A.3a).
    // `slabGrow` mm more of each slab towards the model.
    auto keepOut = [&](double slabGrow) {
        core::Mesh m = ctx.stockModel;
        addCylinder(m, -1.0, xMinModel + slabGrow, slabRadius, 96);
        addCylinder(m, xMaxModel - slabGrow, ctx.L + 1.0, slabRadius, 96);
        addPrism(m, ctx.stockModel, plan.faceChart, plan.charts, JobPlan::ChartInfo::Kind::Bottom, xMinModel);
        addPrism(m, ctx.stockModel, plan.faceChart, plan.charts, JobPlan::ChartInfo::Kind::Top, xMaxModel);
        return m;
    };
    core::Mesh keepSides = keepOut(0.0);
    // The finishing's keep-out: the roughing leaves its radial allowance on the slabs' faces
    // too (its floor holds the allowance off them), and the sides never remove it: the
    // finishing tool, its shank and holder must keep off the slabs as they are, the
    // allowance (and a cell) further in.
    const core::Mesh keepFinish = keepOut(params.radialAllowance + params.gridCell);

    // Grids (work frame). Sides: x over the stock, y across it; ends: the end face.
    const double cell = params.gridCell;
    const int sideNx = static_cast<int>(std::ceil(ctx.L / cell)) + 1;
    // Across the stock the grid reaches a cutter diameter beyond it, so that the cutter can
    // stand outside the stock and clear its edge.
    const double halfW = std::ceil((ctx.Rs + rough.diameter + params.radialAllowance + 2 * cell) / cell) * cell;
    const int sideNy = static_cast<int>(std::lround(2 * halfW / cell)) + 1;
    const int endN = sideNy;

    // Per side setup: the target in its frame, its finishing masks and covariances.
    struct SideData {
        core::Mesh work;
        std::unique_ptr<DropCutter> dc;
        core::Mesh finishWork;                 ///< keepFinish in the setup frame
        std::unique_ptr<DropCutter> finishDc;  ///< the finishing's target
    };
    std::vector<SideData> sideData(sides.size());
    const Cutter finishCutter = cutterOf(finish);
    const double Rb = finishCutter.diameter / 2;
    // The shank and holder of the finishing tool are kept off the target (FinishingInput::
    // above) with a margin above the scallop height: the finished surface they pass is the
    // target plus its scallops (the bands' floor leaves finished cells to this test), and on
    // the steep walls the passes run along, the scallops between passes 0.28 mm apart stand
    // about 0.1 mm off a 65 deg wall (0.05 let the shank graze them, fresa verify at 0.05 mm).
    const double finishPartMargin = std::max(0.1, 2 * params.finishing.scallop);
    const std::vector<FinishingInput::ToolPart> finishAbove = toolParts(finish, finishPartMargin);
    auto finishingInput = [&](const DropCutter* dc) {
        FinishingInput fi;
        fi.target = dc;
        fi.cutter = finishCutter;
        fi.above = finishAbove;
        fi.finishedTolerance = finishPartMargin;
        return fi;
    };
    // The roughing floor: the flat cutter with the allowances, and its shank and holder
    // kept off the target (and the kept slabs) by the same rule.
    const Cutter roughFloorCutter = flatCutter(rough.diameter + 2 * params.radialAllowance);
    const std::vector<FinishingInput::ToolPart> roughAbove = toolParts(rough, params.radialAllowance);
    auto roughFloor = [&](const DropCutter& dc, double x0, double y0, int nx, int ny) {
        std::vector<double> z = dc.dropGrid(roughFloorCutter, x0, y0, cell, nx, ny, -1e9);
        job.dropSamples += z.size();
        for (double& v : z) v = v < -1e8 ? -kInf : v + params.axialAllowance;
        for (const auto& part : roughAbove) {
            const std::vector<double> zp = dc.dropGrid(part.cutter, x0, y0, cell, nx, ny, -1e9);
            for (std::size_t i = 0; i < z.size(); ++i)
                if (zp[i] > -1e8) z[i] = std::max(z[i], zp[i] - part.offset);
        }
        return z;
    };
    for (std::size_t k = 0; k < sides.size(); ++k) {
        sideData[k].work = transformed(keepSides, sides[k].frame);
        sideData[k].dc = std::make_unique<DropCutter>(sideData[k].work);
        sideData[k].finishWork = transformed(keepFinish, sides[k].frame);
        sideData[k].finishDc = std::make_unique<DropCutter>(sideData[k].finishWork);
        progress.report(0.02 + 0.03 * double(k + 1) / sides.size(), "job setups");
    }

    // Order of the sides: conflict matrix of eq. A.7, greedy order of eq. A.9. M(c, d) is
    // the area of the faces of setup d that setup c's finishing would reach (they face
    // c's tool, lie in c's finishing region and the ball touches them there).
    std::vector<GridMask> sideMasks(sides.size());
    std::vector<std::array<double, 3>> sideCov(sides.size());
    for (std::size_t k = 0; k < sides.size(); ++k) {
        const core::Mesh workModel = transformed(ctx.stockModel, sides[k].frame);
        std::vector<std::uint32_t> up;
        for (auto f : sides[k].faces)
            if ((sides[k].frame.rotation * ctx.normal[f]).z() > 0.0) up.push_back(f);
        double cov[3] = {0, 0, 0};
        sideMasks[k] = faceMask(workModel, up, 0.0, -halfW, cell, sideNx, sideNy, params.overlap, xMinModel + Rb + cell, xMaxModel - Rb - cell, cov);
        sideCov[k] = {cov[0], cov[1], cov[2]};
    }
    // Points of face f (stock frame) a finishing must touch: its centroid, and with `whole`
    // also its corners pulled a quarter of the way in (a face is declared finished only when
    // the ball touches it all over; the centroid alone passed faces in narrow gaps that kept
    // 2 mm of stock, fresa verify on the kitten).
    auto facePoints = [&](std::uint32_t f, bool whole) {
        std::vector<Vec3> pts{ctx.centroid[f]};
        if (whole)
            for (const core::Index v : ctx.stockModel.face(f))
                pts.push_back(ctx.stockModel.vertices[v] + 0.25 * (ctx.centroid[f] - ctx.stockModel.vertices[v]));
        return pts;
    };
    auto reachable = [&](std::size_t setup, std::uint32_t f, bool whole) {
        const Frame& fr = sides[setup].frame;
        const Vec3 n = fr.rotation * ctx.normal[f];
        if (n.z() <= 0.0) return false;
        const FinishingInput fi = finishingInput(sideData[setup].finishDc.get());
        for (const Vec3& q : facePoints(f, whole)) {
            const Vec3 p = fr.apply(q);
            if (!sideMasks[setup].at(p.x(), p.y())) return false;
            const Vec3 c = p + Rb * n;  // ball touching the face there
            if (dropTool(fi, c.x(), c.y()) > c.z() - Rb + 0.01) return false;
        }
        return true;
    };
    std::vector<std::size_t> order;
    {
        const std::size_t n = sides.size();
        std::vector<std::vector<double>> M(n, std::vector<double>(n, 0.0));
        tbb::parallel_for(std::size_t(0), n, [&](std::size_t c) {
            for (std::size_t d = 0; d < n; ++d) {
                if (d == c) continue;
                double sum = 0;
                for (auto f : sides[d].faces)
                    if (reachable(c, f, false)) sum += ctx.area[f];
                M[c][d] = sum;
            }
        });
        order = greedyConflictOrder(M);
    }
    progress.report(0.08, "job order");

    // The rest stock, simulated as the setups' roughing programs run.
    auto tRest = Clock::now();
    DexelStock rest = DexelStock::cylinder(plan.stock.diameter, ctx.L, params.restResolution);
    job.timings.rest += since(tRest);

    // Sides, then the first end, the mold for it, the second end (seed A.3.5, Fig. A.22).
    const int total = static_cast<int>(sides.size()) + (params.rotaryFinishing ? 1 : 0) + (params.endSetups ? 3 : 0);
    std::vector<std::string> finishingWarnings;
    std::vector<char> reached(F, 0);  // faces some setup's finishing touches

    auto buildProgram = [&](Setup& s, int number) {
        gcode::ProgramHeader h;
        h.setup = s.title;
        for (const auto& op : s.operations)
            if (std::none_of(h.tools.begin(), h.tools.end(), [&](const auto& t) { return t.tool == op.tool.id; }))
                h.tools.push_back({op.tool.id, op.tool.name, op.tool.diameter});
        h.stock = s.kind == Setup::Kind::Mold
                      ? "block " + fmt(4 * halfW / 2, 0) + " x " + fmt(4 * halfW / 2, 0) + " mm, " + params.material + " or MDF"
                      : "cylinder D" + fmt(plan.stock.diameter) + " x " + fmt(ctx.L) + " mm, " + params.material;
        h.zero = s.kind == Setup::Kind::Side
                     ? "X = 0 at the stock's left (chuck) face, Y = Z = 0 on the rotary axis, A = 0 at the stock's mark"
                 : s.kind == Setup::Kind::Mold ? "X = Y = 0 at the mold block's centre, Z = 0 on its top face"
                                               : "X = Y = 0 on the stock's axis (centre of the end face), Z = 0 on the end face";
        h.notes = s.mounting;
        gcode::ProgramBuilder b(h);
        b.comment(s.title);
        int loaded = -1;
        const double safe = s.kind == Setup::Kind::Side ? clearZ : params.clearance;
        for (const auto& op : s.operations) {
            if (op.path.empty()) continue;
            b.comment(op.name + ": " + op.tool.name + ", " + fmt(op.rpm, 0) + " rpm, feed " + fmt(op.feed, 0) + " mm/min");
            if (loaded != op.tool.id) {
                if (loaded >= 0) b.rapid({std::nullopt, std::nullopt, safe, std::nullopt});
                b.toolChange(op.tool.id, op.tool.name, op.tool.diameter);
                b.spindle(op.rpm, gcode::SpindleDirection::Clockwise);
                loaded = op.tool.id;
            }
            b.rapid({std::nullopt, std::nullopt, safe, std::nullopt});
            // A turns only at the clearance radius (issue 4, "Links and safety").
            if (s.kind == Setup::Kind::Side) b.rapid({std::nullopt, std::nullopt, std::nullopt, s.aDeg});
            emitPath(b, op.path, op.feed, op.plungeFeed, op.stockBefore, op.tool.diameter / 2);
            b.rapid({std::nullopt, std::nullopt, safe, std::nullopt});
        }
        b.end(safe);
        s.program = b.take();
        s.estimatedSeconds = estimateSeconds(s.program, machine);
        s.program.header.estimatedSeconds = s.estimatedSeconds;
        (void)number;
    };

    auto tRough = Clock::now();
    int number = 0;
    const double progressSpan = 0.9 / std::max(1, total);
    for (std::size_t oi = 0; oi < order.size(); ++oi) {
        const std::size_t k = order[oi];
        SetupPlan& sp = sides[k];
        core::SubProgress sub(progress, 0.08 + progressSpan * number, 0.08 + progressSpan * (number + 1));
        ++number;
        Setup s;
        s.kind = Setup::Kind::Side;
        s.aDeg = sp.aDeg;
        s.charts = sp.charts;
        s.frame = sp.frame;
        char nameBuf[32];
        std::snprintf(nameBuf, sizeof nameBuf, "side-a%03d", static_cast<int>(std::lround(sp.aDeg)) % 360);
        s.name = nameBuf;
        std::string chartList;
        for (int c : sp.charts) chartList += (chartList.empty() ? "" : ", ") + std::to_string(c);
        s.title = "setup " + std::to_string(number) + " of " + std::to_string(total) + ": side, A = " + fmt(sp.aDeg, 3) +
                  " deg, chart" + (sp.charts.size() > 1 ? "s " : " ") + chartList;
        s.mounting = {"Clamp the stock cylinder in the 4th-axis chuck, tail-stock centre engaged; the stock's axis is the rotary axis.",
                      "Zero X on the stock's left (chuck-side) face, Y and Z on the rotary axis (touch off the stock's top at Z = " +
                          fmt(ctx.Rs, 3) + " mm).",
                      "A = 0 at the mark made on the stock in setup 1; this program turns A to " + fmt(sp.aDeg, 3) +
                          " deg at Z " + fmt(clearZ, 1) + " mm."};

        // Roughing: the rest material top and the floor of the flat cutter with the allowance.
        sub.report(0.0, "rest stock");
        auto t0 = Clock::now();
        const HeightGrid top = restTop(rest, sp.frame, 0.0, -halfW, cell, sideNx, sideNy, ctx.Rs + 0.5, -ctx.Rs, params.restResolution);
        job.timings.rest += since(t0);
        t0 = Clock::now();
        RoughingInput ri;
        ri.stockTop = top;
        ri.floor = HeightGrid{0.0, -halfW, cell, sideNx, sideNy, roughFloor(*sideData[k].dc, 0.0, -halfW, sideNx, sideNy)};
        holderAwareFloor(ri.floor, top, rough, ctx.roughing.stepdown);
        Operation ro = roughIn(ri, clearZ, sub, 0.05, "roughing", s.warnings);
        ro.stockBefore = top;
        job.timings.roughing += since(t0);

        // Simulate the roughing on the rest stock (the next setups start from it).
        t0 = Clock::now();
        {
            const SimCutter sc = simCutterOf(rough);
            for (std::size_t i = 1; i < ro.path.moves.size(); ++i) {
                const Vec3& a = ro.path.moves[i - 1].to;
                const Vec3& b2 = ro.path.moves[i].to;
                rest.cut(sc, {a.x(), a.y(), a.z(), sp.aDeg}, {b2.x(), b2.y(), b2.z(), sp.aDeg});
                if ((i & 1023) == 0) sub.check();
            }
        }
        const HeightGrid topAfter = restTop(rest, sp.frame, 0.0, -halfW, cell, sideNx, sideNy, ctx.Rs + 0.5, -ctx.Rs, params.restResolution);
        job.timings.rest += since(t0);
        // After the roughing: the walls it leaves are what its holder could meet.
        if (auto w = holderCheck(ro.path, topAfter, rough, "roughing"); !w.empty()) s.warnings.push_back(w);

        // Finishing: one raster per setup over the union of its charts' regions (or the
        // rotary spiral after the last side setup).
        std::optional<Operation> finishOp;
        if (!params.rotaryFinishing) {
            t0 = Clock::now();
            FinishingInput fi = finishingInput(sideData[k].finishDc.get());
            fi.region = sideMasks[k];
            fi.stockTop = topAfter;
            // The shank and holder clear the material as each top-down band finds it
            // (FinishingInput::clearanceParts).
            fi.clearanceStock = topAfter;
            fi.clearanceParts = widerParts(finish, topAfter.cell, 2.0, 1.5);
            fi.floorZ = -ctx.Rs - 1;
            FinishingResult fr = finishRegion(fi, clearZ, sideCov[k], sub, 0.55);
            Operation fo = finishingOp("finishing chart" + std::string(sp.charts.size() > 1 ? "s " : " ") + chartList + " (raster " +
                      fmt(fr.rasterAngleDeg, 0) + " deg, stepover " + fmt(fr.stepover, 3) + " mm)", std::move(fr));
            fo.stockBefore = topAfter;
            job.timings.finishing += since(t0);
            // (No holder check of the finishing against topAfter: its bands cut that material
            // from the top down, and keep the shank and holder off it as they find it; the
            // verification simulates the contact.)
            finishOp = std::move(fo);

            // Faces of these charts the ball cannot touch from here.
            for (auto f : sp.faces)
                if (reachable(k, f, true)) reached[f] = 1;
                else s.unreachableArea += ctx.area[f];
        }
        s.operations.push_back(std::move(ro));
        if (finishOp) s.operations.push_back(std::move(*finishOp));
        auto tp = Clock::now();
        buildProgram(s, number);
        job.timings.programs += since(tp);
        job.setups.push_back(std::move(s));
    }
    (void)tRough;

    // Continuous rotary finishing of the side zone (rotary.hpp), on the material the side
    // roughing left, with the ends still clamped: the keep-out mesh is its target.
    if (params.rotaryFinishing) {
        core::SubProgress sub(progress, 0.08 + progressSpan * number, 0.08 + progressSpan * (number + 1));
        ++number;
        auto t0 = Clock::now();
        Setup s;
        s.kind = Setup::Kind::Side;
        s.rotary = true;
        s.aDeg = 0;
        s.name = "rotary";
        s.frame.rotation = rotX(0.0);
        for (const auto& sp : sides) s.charts.insert(s.charts.end(), sp.charts.begin(), sp.charts.end());
        std::sort(s.charts.begin(), s.charts.end());
        s.title = "setup " + std::to_string(number) + " of " + std::to_string(total) +
                  ": side zone, continuous rotary finishing";
        s.mounting = {"The stock stays clamped as for the side setups (chuck and tail-stock centre).",
                      "Zero as for the side setups: X on the stock's left face, Y and Z on the rotary axis, A = 0 at the "
                      "mark; A turns continuously in one direction (" +
                          std::string("no cable or hose may wrap around the rotary axis") + ")."};
        sub.report(0.0, "rotary: rest stock");
        // The rest at its own resolution; the shank and the flute limit widened and lowered by
        // a cell, as widerParts does for the rasters (what lies between the samples is
        // cleared too).
        // A mesh cell of at least 0.5 mm keeps the rest mesh small (its triangles are built
        // into an index per angle); the widening below makes up for the coarser cell.
        const double restCell = std::max(params.restResolution, 0.5);
        const core::Mesh restMesh = rest.mesh(restCell, sub);
        job.timings.rest += since(t0);
        RotaryInput in;
        in.target = &keepSides;
        in.rest = &restMesh;
        in.cutter = finishCutter;
        for (const auto& p : finishAbove) in.above.push_back({p.cutter, p.offset});
        in.fluteLength = std::max(0.0, finish.fluteLength - restCell);
        in.shankDiameter = std::max(finish.shankDiameter, finish.diameter) + 2 * restCell;
        in.holderDiameter = finish.holderDiameter;
        in.stickout = finish.stickout;
        in.x0 = xMinModel + Rb + cell;
        in.x1 = xMaxModel - Rb - cell;
        in.outerRadius = ctx.Rs;
        in.clearanceZ = clearZ;
        in.floor = Rb;
        RotaryParams rp = params.rotary;
        core::SubProgress rsub(sub, 0.1, 0.95);
        const RotaryResult rr = runRotaryFinishing(in, rp, rsub);
        job.dropSamples += rr.samples;
        Operation o;
        o.name = "rotary finishing (spiral, " + std::to_string(rr.turns) + " turns, " + fmt(rr.stepover, 3) +
                 " mm per turn, " + std::to_string(rr.anglesPerTurn) + " samples per turn)";
        o.tool = finish;
        o.rpm = ctx.finishRpm;
        o.feed = ctx.finishFeed;
        o.plungeFeed = ctx.finishPlunge;
        o.path = rr.path;
        o.stepover = rr.stepover;
        o.notes = rr.warnings;
        for (const auto& w : rr.warnings) s.warnings.push_back(w);
        // Reach: a side face is finished when the ball touching it at its centroid sits
        // where the spiral puts the tip (within the scallop), at the nearest sample angle.
        const int n = rr.anglesPerTurn;
        for (const auto& sp : sides)
            for (auto f : sp.faces) {
                const Vec3 c = ctx.centroid[f] + Rb * ctx.normal[f];  // ball centre, stock frame
                const double rho = std::hypot(c.y(), c.z());
                bool ok = false;
                if (c.x() >= in.x0 && c.x() <= in.x1 && rho > Rb) {
                    double a = 90.0 - std::atan2(c.z(), c.y()) / kDeg;
                    a = std::fmod(a, 360.0);
                    if (a < 0) a += 360.0;
                    const int j = static_cast<int>(std::lround(a / 360.0 * n)) % n;
                    // The spiral's samples at angle index j: x grows by the stepover per turn.
                    const double t = (c.x() - in.x0) / rr.stepover;  // turns from the start
                    const auto k0 = static_cast<std::size_t>(std::max(0.0, std::floor(t - double(j) / n))) * n + j;
                    // The tip where the spiral passes the centroid, between its two turns.
                    const std::size_t k1 = k0 + static_cast<std::size_t>(n);
                    double tip = -kInf;
                    if (k1 < rr.tips.size()) {
                        const double xk0 = in.x0 + (in.x1 - in.x0) * double(k0) / double(rr.tips.size() - 1);
                        const double w = std::clamp((c.x() - xk0) / rr.stepover, 0.0, 1.0);
                        tip = (1 - w) * rr.tips[k0] + w * rr.tips[k1];
                    } else if (k0 < rr.tips.size()) {
                        tip = rr.tips[k0];
                    }
                    ok = tip > -kInf && tip <= rho - Rb + params.rotary.scallop + 0.02;
                }
                if (ok) reached[f] = 1;
                else s.unreachableArea += ctx.area[f];
            }
        s.operations.push_back(std::move(o));
        job.timings.finishing += since(t0);
        auto tp = Clock::now();
        buildProgram(s, number);
        job.timings.programs += since(tp);
        job.setups.push_back(std::move(s));
    }

    // The mold (seed A.3.5: "We generate a mold for the first one to secure and align the
    // model to the machine during the fabrication of the second region"; Fig. A.22b): a
    // pocket in a block, the negative of the part's lower surface as it stands for the
    // second end. Seen from below in the second end's frame the part is a height field
    // (the lowest model point per cell), so it can be lowered into the pocket; the pocket
    // is that surface, lowered so the part sits moldDepth deep, with a seat clearance.
    auto makeMold = [&](const Frame& secondFrame, bool secondTop, int index, core::Progress& sub) {
        Setup m;
        m.kind = Setup::Kind::Mold;
        m.name = "mold";
        m.title = "setup " + std::to_string(index) + " of " + std::to_string(total) + ": mold for the " +
                  (secondTop ? "bottom" : "top") + " end, 3 axes";
        const double seatClearance = params.radialAllowance + 0.1;  // surfaces left at the allowance fit too
        const double firstSlab = secondTop ? ctx.xb : ctx.L - ctx.xt;
        const double moldDepth = std::clamp(firstSlab + 2.0, 3.0, 15.0);
        core::Mesh mirrored = transformed(ctx.stockModel, secondFrame);
        for (auto& v : mirrored.vertices) v.z() = -v.z();
        const DropCutter below(mirrored);
        const Cutter point = flatCutter(1e-3);
        std::vector<double> low = below.dropGrid(point, -halfW, -halfW, cell, endN, endN, -1e9);
        double zmin = kInf;
        for (double& z : low) {
            z = z < -1e8 ? kInf : -z;  // lowest model point over the cell
            zmin = std::min(zmin, z);
        }
        HeightGrid seat{-halfW, -halfW, cell, endN, endN, std::vector<double>(low.size(), 0.0)};
        for (std::size_t i = 0; i < low.size(); ++i)
            if (low[i] < kInf) seat.z[i] = std::min(0.0, low[i] - zmin - moldDepth + seatClearance);
        // The mold's material top as a mesh (one vertex per cell) for the drop-cutter.
        core::Mesh surface;
        for (int j = 0; j < endN; ++j)
            for (int i = 0; i < endN; ++i)
                surface.addVertex({-halfW + i * cell, -halfW + j * cell, seat.z[static_cast<std::size_t>(j) * endN + i]});
        for (int j = 0; j + 1 < endN; ++j)
            for (int i = 0; i + 1 < endN; ++i) {
                const auto a = static_cast<core::Index>(j * endN + i), b = a + 1, c = a + static_cast<core::Index>(endN), d = c + 1;
                surface.addTriangle(a, b, d);
                surface.addTriangle(a, d, c);
            }
        const DropCutter dc(surface);
        const double side = 2 * halfW;
        m.mounting = {"Clamp a block of " + params.material + " (or MDF) at least " + fmt(side, 0) + " x " + fmt(side, 0) + " x " +
                          fmt(moldDepth + 8, 0) + " mm flat on the table.",
                      "Zero X and Y at the block's centre and Z on its top face; keep the block clamped after this program: "
                      "the next program uses the same X Y zero.",
                      "The pocket holds the part " + fmt(moldDepth, 1) + " mm deep with " + fmt(seatClearance, 1) +
                          " mm clearance."};
        RoughingInput ri;
        ri.stockTop = HeightGrid{-halfW, -halfW, cell, endN, endN, std::vector<double>(low.size(), 0.0)};
        ri.floor = HeightGrid{-halfW, -halfW, cell, endN, endN, roughFloor(dc, -halfW, -halfW, endN, endN)};
        for (double& z : ri.floor.z) z = std::min(z, 0.0);
        Operation ro = roughIn(ri, params.clearance, sub, 0.0, "roughing the pocket", m.warnings);
        ro.stockBefore = ri.stockTop;
        // Finishing where the pocket is.
        std::vector<std::uint32_t> faces;
        for (std::size_t f = 0; f < surface.faceCount(); ++f) {
            const auto idx = surface.face(f);
            if (surface.vertices[idx[0]].z() < -1e-3 || surface.vertices[idx[1]].z() < -1e-3 || surface.vertices[idx[2]].z() < -1e-3)
                faces.push_back(static_cast<std::uint32_t>(f));
        }
        double cov[3] = {0, 0, 0};
        FinishingInput fi = finishingInput(&dc);
        fi.region = faceMask(surface, faces, -halfW, -halfW, cell, endN, endN, params.overlap, -kInf, kInf, cov);
        fi.stockTop = ri.stockTop;
        {
            HeightGrid left = ri.floor;
            for (std::size_t i = 0; i < left.z.size(); ++i) left.z[i] = std::min(0.0, left.z[i] + ctx.roughing.stepdown);
            fi.clearanceParts = widerParts(finish, left.cell, 2.0, 1.5);
            fi.clearanceStock = std::move(left);
        }
        fi.floorZ = -moldDepth - 1;
        FinishingResult fr = finishRegion(fi, params.clearance, {cov[0], cov[1], cov[2]}, sub, 0.5);
        Operation fo = finishingOp("finishing the pocket (raster " + fmt(fr.rasterAngleDeg, 0) + " deg, stepover " + fmt(fr.stepover, 3) + " mm)", std::move(fr));
        fo.stockBefore = ri.stockTop;
        m.operations.push_back(std::move(ro));
        m.operations.push_back(std::move(fo));
        m.moldDepth = moldDepth;  // m.frame stays the identity: the block is not the stock
        return m;
    };

    // End setups (seed A.3.5): 3-axis, after unclamping; the first stands on the other end's
    // slab, the second in the mold of the first.
    if (params.endSetups) {
        for (int e = 0; e < 2; ++e) {
            const bool topEnd = params.bottomFirst ? e == 1 : e == 0;
            Frame endFrame;
            if (topEnd) {
                endFrame.rotation << 0, 1, 0, 0, 0, 1, 1, 0, 0;
                endFrame.offset = Vec3(0, 0, -ctx.L);
            } else {
                endFrame.rotation << 0, 1, 0, 0, 0, -1, -1, 0, 0;
                endFrame.offset = Vec3::Zero();
            }
            if (e == 1) {
                core::SubProgress sub(progress, 0.08 + progressSpan * number, 0.08 + progressSpan * (number + 1));
                ++number;
                auto t0 = Clock::now();
                Setup mold = makeMold(endFrame, topEnd, number, sub);
                job.timings.roughing += since(t0);
                auto tp = Clock::now();
                buildProgram(mold, number);
                job.timings.programs += since(tp);
                job.setups.push_back(std::move(mold));
            }
            core::SubProgress sub(progress, 0.08 + progressSpan * number, 0.08 + progressSpan * (number + 1));
            ++number;
            Setup s;
            s.kind = e == 0 ? Setup::Kind::EndFirst : Setup::Kind::EndSecond;
            s.name = topEnd ? "end-top" : "end-bottom";
            s.frame = endFrame;
            for (const auto& c : plan.charts)
                if (c.kind == (topEnd ? JobPlan::ChartInfo::Kind::Top : JobPlan::ChartInfo::Kind::Bottom)) s.charts.push_back(c.id);
            std::string chartList;
            for (int c : s.charts) chartList += (chartList.empty() ? "" : ", ") + std::to_string(c);
            s.title = "setup " + std::to_string(number) + " of " + std::to_string(total) + ": " + (topEnd ? "top" : "bottom") +
                      " end, 3 axes" + (chartList.empty() ? "" : ", chart " + chartList);
            const double slabLen = topEnd ? ctx.L - ctx.xt : ctx.xb;
            if (e == 0) {
                s.mounting = {"Unclamp the part from the 4th axis. Stand it on its " + std::string(topEnd ? "bottom" : "top") +
                                  " end face and clamp the " + fmt(topEnd ? ctx.xb : ctx.L - ctx.xt) + " mm stub of stock cylinder there in a vise, "
                                  "axis vertical.",
                              "Zero X and Y on the stock's axis (centre of the end face), Z on the end face."};
            } else {
                s.mounting = {"Stand the part in the mold of the previous program (its " + std::string(topEnd ? "bottom" : "top") +
                                  " end in the pocket, the " + std::string(topEnd ? "top" : "bottom") +
                                  " end up), the mold still clamped where it was milled.",
                              "Keep X and Y zero at the mold's centre (the stock's axis); zero Z on the part's end face."};
            }
            s.mounting.push_back("The " + fmt(slabLen) + " mm of stock around this end is waste: this program removes it "
                                 "down to the part within the tool's reach; cut the remaining stubs free by hand.");

            // The target: the model, and the other end kept out of reach (its clamp or mold).
            core::Mesh keep = ctx.stockModel;
            if (topEnd) addCylinder(keep, -1.0, ctx.xb, slabRadius + 20.0, 96);
            else addCylinder(keep, ctx.xt, ctx.L + 1.0, slabRadius + 20.0, 96);
            const core::Mesh work = transformed(keep, s.frame);
            const DropCutter dc(work);
            auto t0 = Clock::now();
            const HeightGrid top = restTop(rest, s.frame, -halfW, -halfW, cell, endN, endN, 0.5, -ctx.L, params.restResolution);
            job.timings.rest += since(t0);
            t0 = Clock::now();
            RoughingInput ri;
            ri.stockTop = top;
            ri.floor = HeightGrid{-halfW, -halfW, cell, endN, endN, {}};
            ri.floor.z = roughFloor(dc, -halfW, -halfW, endN, endN);
            // The sides below this end's slab were roughed from the sides: the end roughs its
            // slab (and 1 mm more), not the whole length of the part.
            for (double& z : ri.floor.z) z = std::max(z, -(slabLen + 1.0));
            holderAwareFloor(ri.floor, top, rough, ctx.roughing.stepdown);
            Operation ro = roughIn(ri, params.clearance, sub, 0.05, "roughing", s.warnings);
            ro.stockBefore = top;
            job.timings.roughing += since(t0);

            // Finishing: every face in this end's slab (or of its chart) that looks at the tool.
            t0 = Clock::now();
            std::vector<std::uint32_t> faces;
            for (std::size_t f = 0; f < F; ++f) {
                const auto kind = plan.charts[static_cast<std::size_t>(plan.faceChart[f])].kind;
                const bool mine = kind == (topEnd ? JobPlan::ChartInfo::Kind::Top : JobPlan::ChartInfo::Kind::Bottom);
                const bool inSlab = topEnd ? ctx.centroid[f].x() >= ctx.xt : ctx.centroid[f].x() <= ctx.xb;
                if ((mine || inSlab) && (s.frame.rotation * ctx.normal[f]).z() > 0.05) faces.push_back(static_cast<std::uint32_t>(f));
            }
            double cov[3] = {0, 0, 0};
            const core::Mesh workModel = transformed(ctx.stockModel, s.frame);
            const GridMask mask = faceMask(workModel, faces, -halfW, -halfW, cell, endN, endN, params.overlap, -kInf, kInf, cov);
            FinishingInput fi = finishingInput(&dc);
            fi.region = mask;
            fi.stockTop = top;
            // The end's own roughing is not simulated: its floor (with the allowance) bounds
            // the material it leaves.
            {
                HeightGrid left = ri.floor;
                for (std::size_t i = 0; i < left.z.size(); ++i) left.z[i] = std::min(top.z[i], left.z[i] + ctx.roughing.stepdown);
                fi.clearanceParts = widerParts(finish, left.cell, 2.0, 1.5);
                fi.clearanceStock = std::move(left);
            }
            fi.floorZ = -ctx.L;
            FinishingResult fr = finishRegion(fi, params.clearance, {cov[0], cov[1], cov[2]}, sub, 0.55);
            Operation fo = finishingOp("finishing " + std::string(topEnd ? "top" : "bottom") + " end (raster " + fmt(fr.rasterAngleDeg, 0) +
                      " deg, stepover " + fmt(fr.stepover, 3) + " mm)", std::move(fr));
            fo.stockBefore = top;  // the end's roughing is not simulated: the material before it bounds the rest
            job.timings.finishing += since(t0);
            // (The end setups' holder check against the stock is not done yet: the rest
            // simulation follows the side setups only.)
            const auto endKind = topEnd ? JobPlan::ChartInfo::Kind::Top : JobPlan::ChartInfo::Kind::Bottom;
            for (auto f : faces) {
                const Vec3 n = s.frame.rotation * ctx.normal[f];
                bool ok = true;
                for (const Vec3& q : facePoints(f, true)) {
                    const Vec3 p = s.frame.apply(q);
                    const Vec3 c = p + Rb * n;
                    ok = ok && mask.at(p.x(), p.y()) && dropTool(fi, c.x(), c.y()) <= c.z() - Rb + 0.01;
                }
                if (ok) reached[f] = 1;
                else if (plan.charts[static_cast<std::size_t>(plan.faceChart[f])].kind == endKind) s.unreachableArea += ctx.area[f];
            }
            s.operations.push_back(std::move(ro));
            s.operations.push_back(std::move(fo));
            auto tp = Clock::now();
            buildProgram(s, number);
            job.timings.programs += since(tp);
            job.setups.push_back(std::move(s));
        }
    }

    for (const auto& s : job.setups) job.estimatedSeconds += s.estimatedSeconds;
    job.warnings = ctx.warnings;
    double unreached = 0, surface = 0;
    for (std::size_t f = 0; f < F; ++f) {
        surface += ctx.area[f];
        if (!reached[f]) {
            unreached += ctx.area[f];
            job.unreachableFaces.push_back(static_cast<std::uint32_t>(f));
        }
    }
    job.unreachableArea = unreached;
    if (unreached > 0)
        job.warnings.push_back(fmt(unreached, 1) + " mm^2 (" + fmt(100 * unreached / surface, 1) + " %) of the model's surface "
                               "cannot be touched by the " + finish.name + " from any setup (narrow features, walls the "
                               "shank or holder cannot follow, faces that face no setup): it keeps the roughing allowance");
    for (const auto& s : job.setups)
        for (const auto& w : s.warnings) job.warnings.push_back(s.name + ": " + w);
    job.timings.total = since(tStart);
    progress.report(1.0, "job");
    return job;
}

} // namespace fresa::cam
