// Fresa — exact drop-cutter (flat, ball, bull) over a grid index, and scallop stepovers.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// See fresa/cam/drop_cutter.hpp for the geometry. Per triangle the contact height
// g(q) = q.z - f(|q.xy - c|) is concave over the triangle, so its maximum is the facet
// contact if that lies inside the triangle, else the maximum along one of the edges
// (clipped to the cutter's disc), itself a 1-D concave maximisation with closed forms
// for the flat (linear: an end of the clipped interval) and the ball (sphere vs line:
// the optimum of z(s) + sqrt(Rp^2 - s^2)), and a safeguarded bisection on g' for the bull.
#include "fresa/cam/drop_cutter.hpp"

#include "drop_contact.hpp"

#include "fresa/core/error.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <numeric>
#include <string>

namespace fresa::cam {

using namespace contact;  // the per-triangle arithmetic, shared with the rotary line index

struct DropCutter::Index {
    std::vector<Tri> tris;
    // Grid over the XY box [x0, x0 + nx*cell] x [y0, y0 + ny*cell].
    double x0 = 0, y0 = 0, cell = 1, invCell = 1;
    int nx = 0, ny = 0;
    std::vector<std::uint32_t> cellStart;  ///< nx*ny + 1 offsets into entries
    std::vector<Entry> entries;            ///< per cell, sorted by top descending
    std::vector<float> cellTop;            ///< top of a cell's first entry, -inf when empty
    std::vector<Entry> big;                ///< triangles covering many cells, sorted by top descending

    double drop(const Query& q) const;
};

namespace {

/// Runs the entries while their top is above the best; returns the improved best.
inline double scanList(const Query& q, const Tri* tris, const Entry* begin, const Entry* end, double best)
{
    const double xlo = q.x - q.R, xhi = q.x + q.R, ylo = q.y - q.R, yhi = q.y + q.R;
    for (const Entry* e = begin; e != end; ++e) {
        if (static_cast<double>(e->top) <= best) break;
        const Tri& t = tris[e->tri];
        if (t.xmin > xhi || t.xmax < xlo || t.ymin > yhi || t.ymax < ylo) continue;
        // Distance from the axis to the triangle's box: farther than R touches nothing.
        const double dx = std::max({t.xmin - q.x, 0.0, q.x - t.xmax});
        const double dy = std::max({t.ymin - q.y, 0.0, q.y - t.ymax});
        if (dx * dx + dy * dy > q.R2) continue;
        best = std::max(best, triangleContact(q, t, best));
    }
    return best;
}

} // namespace

double DropCutter::Index::drop(const Query& q) const
{
    double best = -kInf;
    best = scanList(q, tris.data(), big.data(), big.data() + big.size(), best);
    if (nx == 0) return best;
    // Cell of a coordinate, clamped to [-1, n] in double first so that far queries cannot overflow.
    auto cellOf = [&](double v, double origin, int n) {
        return static_cast<int>(std::clamp(std::floor((v - origin) * invCell), -1.0, static_cast<double>(n)));
    };
    const int i0 = std::max(0, cellOf(q.x - q.R, x0, nx)), i1 = std::min(nx - 1, cellOf(q.x + q.R, x0, nx));
    const int j0 = std::max(0, cellOf(q.y - q.R, y0, ny)), j1 = std::min(ny - 1, cellOf(q.y + q.R, y0, ny));
    if (i0 > i1 || j0 > j1) return best;
    auto visit = [&](int i, int j) {
        const std::size_t c = static_cast<std::size_t>(j) * static_cast<std::size_t>(nx) + static_cast<std::size_t>(i);
        if (static_cast<double>(cellTop[c]) <= best) return;
        const double cx0 = x0 + i * cell, cy0 = y0 + j * cell;
        const double dx = std::max({cx0 - q.x, 0.0, q.x - (cx0 + cell)});
        const double dy = std::max({cy0 - q.y, 0.0, q.y - (cy0 + cell)});
        if (dx * dx + dy * dy > q.R2) return;
        best = scanList(q, tris.data(), entries.data() + cellStart[c], entries.data() + cellStart[c + 1], best);
    };
    // The centre cell first: its triangles usually give a high best that prunes the rest.
    const int ic = std::clamp(cellOf(q.x, x0, nx), i0, i1);
    const int jc = std::clamp(cellOf(q.y, y0, ny), j0, j1);
    visit(ic, jc);
    for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i)
            if (i != ic || j != jc) visit(i, j);
    return best;
}

void validateCutter(const Cutter& c)
{
    if (!std::isfinite(c.diameter) || !std::isfinite(c.cornerRadius))
        throw core::UsageError("cutter: diameter and corner radius must be finite (diameter " + num(c.diameter) +
                               " mm, corner radius " + num(c.cornerRadius) + " mm)");
    if (c.diameter <= 0.0) throw core::UsageError("cutter: diameter must be > 0 mm, got " + num(c.diameter));
    const double R = 0.5 * c.diameter;
    switch (c.shape) {
    case CutterShape::Flat:
        if (c.cornerRadius != 0.0)
            throw core::UsageError("flat cutter: corner radius must be 0 mm, got " + num(c.cornerRadius));
        return;
    case CutterShape::Ball:
        if (std::abs(c.cornerRadius - R) > 1e-12 * R)
            throw core::UsageError("ball cutter: corner radius must be diameter/2 = " + num(R) + " mm, got " +
                                   num(c.cornerRadius));
        return;
    case CutterShape::Bull:
        if (!(c.cornerRadius > 0.0 && c.cornerRadius < R))
            throw core::UsageError("bull cutter: corner radius must lie strictly between 0 and diameter/2 = " +
                                   num(R) + " mm, got " + num(c.cornerRadius));
        return;
    }
    throw core::UsageError("cutter: unknown shape");
}

Cutter flatCutter(double diameter) { return Cutter{CutterShape::Flat, diameter, 0.0}; }
Cutter ballCutter(double diameter) { return Cutter{CutterShape::Ball, diameter, 0.5 * diameter}; }
Cutter bullCutter(double diameter, double cornerRadius) { return Cutter{CutterShape::Bull, diameter, cornerRadius}; }

namespace {

/// A cell bigger than the mean triangle keeps most triangles in 1-4 cells; cells beyond this
/// count per triangle go to the shared list instead of being copied everywhere.
constexpr double kCellPerTriangleExtent = 2.0;
constexpr std::size_t kBigTriangleCells = 256;

} // namespace

DropCutter::DropCutter(const core::Mesh& mesh)
{
    mesh.validate("drop-cutter mesh");
    auto index = std::make_shared<Index>();
    bounds_ = mesh.bounds();
    const auto fan = mesh.triangles();
    if (fan.size() > std::numeric_limits<std::uint32_t>::max())
        throw core::InputError("drop-cutter mesh: too many triangles (" + std::to_string(fan.size()) + ")");
    index->tris.resize(fan.size());
    double extentSum = 0.0;
    for (std::size_t i = 0; i < fan.size(); ++i) {
        const core::Vec3& a = mesh.vertices[fan[i][0]];
        const core::Vec3& b = mesh.vertices[fan[i][1]];
        const core::Vec3& c = mesh.vertices[fan[i][2]];
        Tri& t = index->tris[i];
        t.ax = a.x(), t.ay = a.y(), t.az = a.z();
        t.bx = b.x(), t.by = b.y(), t.bz = b.z();
        t.cx = c.x(), t.cy = c.y(), t.cz = c.z();
        core::Vec3 n = (b - a).cross(c - a);
        const double len = n.norm();
        if (len > 0.0 && std::isfinite(len)) {
            n /= len;
            if (n.z() < 0.0) n = -n;
        } else {
            n = core::Vec3::Zero();
        }
        t.nx = n.x(), t.ny = n.y(), t.nz = n.z();
        t.d = n.dot(a);
        t.nxyLen = std::hypot(n.x(), n.y());
        t.xmin = std::min({a.x(), b.x(), c.x()}), t.xmax = std::max({a.x(), b.x(), c.x()});
        t.ymin = std::min({a.y(), b.y(), c.y()}), t.ymax = std::max({a.y(), b.y(), c.y()});
        extentSum += std::max(t.xmax - t.xmin, t.ymax - t.ymin);
    }
    const std::size_t n = fan.size();
    if (n > 0) {
        const double sx = bounds_.max.x() - bounds_.min.x(), sy = bounds_.max.y() - bounds_.min.y();
        // Cell size: a few times the mean triangle extent, and no more cells than 4 per triangle.
        double cell = kCellPerTriangleExtent * extentSum / static_cast<double>(n);
        cell = std::max(cell, std::sqrt(std::max(sx * sy, 0.0) / (4.0 * static_cast<double>(n))));
        cell = std::max({cell, 1e-9 * std::max(sx, sy), 1e-12});
        const int nx = std::max(1, static_cast<int>(std::min(65536.0, std::ceil(sx / cell + 1e-9))));
        const int ny = std::max(1, static_cast<int>(std::min(65536.0, std::ceil(sy / cell + 1e-9))));
        cell = std::max({cell, sx / nx, sy / ny});
        index->x0 = bounds_.min.x(), index->y0 = bounds_.min.y();
        index->cell = cell, index->invCell = 1.0 / cell;
        index->nx = nx, index->ny = ny;
        auto range = [&](const Tri& t, int& i0, int& i1, int& j0, int& j1) {
            i0 = std::clamp(static_cast<int>(std::floor((t.xmin - index->x0) / cell)), 0, nx - 1);
            i1 = std::clamp(static_cast<int>(std::floor((t.xmax - index->x0) / cell)), 0, nx - 1);
            j0 = std::clamp(static_cast<int>(std::floor((t.ymin - index->y0) / cell)), 0, ny - 1);
            j1 = std::clamp(static_cast<int>(std::floor((t.ymax - index->y0) / cell)), 0, ny - 1);
        };
        const std::size_t cells = static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny);
        std::vector<std::uint32_t> count(cells + 1, 0);
        std::vector<std::uint8_t> isBig(n, 0);
        for (std::size_t k = 0; k < n; ++k) {
            int i0, i1, j0, j1;
            range(index->tris[k], i0, i1, j0, j1);
            const std::size_t covered = static_cast<std::size_t>(i1 - i0 + 1) * static_cast<std::size_t>(j1 - j0 + 1);
            if (covered > kBigTriangleCells) {
                isBig[k] = 1;
                continue;
            }
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) ++count[static_cast<std::size_t>(j) * nx + i + 1];
        }
        std::partial_sum(count.begin(), count.end(), count.begin());
        index->cellStart = count;
        index->entries.resize(count.back());
        std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
        for (std::size_t k = 0; k < n; ++k) {
            const Tri& t = index->tris[k];
            const Entry e{roundUpToFloat(std::max({t.az, t.bz, t.cz})), static_cast<std::uint32_t>(k)};
            if (isBig[k]) {
                index->big.push_back(e);
                continue;
            }
            int i0, i1, j0, j1;
            range(t, i0, i1, j0, j1);
            for (int j = j0; j <= j1; ++j)
                for (int i = i0; i <= i1; ++i) index->entries[fill[static_cast<std::size_t>(j) * nx + i]++] = e;
        }
        index->cellTop.assign(cells, -std::numeric_limits<float>::infinity());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cells, 1024), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t c = r.begin(); c != r.end(); ++c) {
                Entry* b = index->entries.data() + index->cellStart[c];
                Entry* e = index->entries.data() + index->cellStart[c + 1];
                std::sort(b, e, byTopDescending);
                if (b != e) index->cellTop[c] = b->top;
            }
        });
        std::sort(index->big.begin(), index->big.end(), byTopDescending);
    }
    index_ = std::move(index);
}

std::size_t DropCutter::triangleCount() const { return index_->tris.size(); }
const core::BoundingBox& DropCutter::bounds() const { return bounds_; }

double DropCutter::drop(const Cutter& cutter, double x, double y, double floor) const
{
    if (!std::isfinite(x) || !std::isfinite(y))
        throw core::UsageError("drop-cutter: non-finite position (" + num(x) + ", " + num(y) + ")");
    Query q = makeQuery(cutter);
    q.x = x, q.y = y;
    return std::max(floor, index_->drop(q));
}

double DropCutter::dropBruteForce(const Cutter& cutter, double x, double y, double floor) const
{
    if (!std::isfinite(x) || !std::isfinite(y))
        throw core::UsageError("drop-cutter: non-finite position (" + num(x) + ", " + num(y) + ")");
    Query q = makeQuery(cutter);
    q.x = x, q.y = y;
    double best = -kInf;
    for (const Tri& t : index_->tris) {
        // A box farther than R from the axis holds no point the cutter can touch.
        const double dx = std::max({t.xmin - x, 0.0, x - t.xmax}), dy = std::max({t.ymin - y, 0.0, y - t.ymax});
        if (dx * dx + dy * dy <= q.R2) best = std::max(best, triangleContact(q, t, -kInf));
    }
    return std::max(floor, best);
}

void DropCutter::drop(const Cutter& cutter, std::span<const Eigen::Vector2d> xy, double floor, std::span<double> out,
                      core::Progress* progress) const
{
    if (out.size() != xy.size())
        throw core::InputError("drop-cutter batch: " + std::to_string(xy.size()) + " positions but " +
                               std::to_string(out.size()) + " outputs");
    const Query base = makeQuery(cutter);
    for (std::size_t i = 0; i < xy.size(); ++i)
        if (!std::isfinite(xy[i].x()) || !std::isfinite(xy[i].y()))
            throw core::UsageError("drop-cutter batch: position " + std::to_string(i) + " is not finite");
    // Blocks so that progress is reported (and a cancel honoured) from the calling thread.
    constexpr std::size_t kBlock = 1 << 15;
    for (std::size_t b0 = 0; b0 < xy.size(); b0 += kBlock) {
        const std::size_t b1 = std::min(xy.size(), b0 + kBlock);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(b0, b1, 64), [&](const tbb::blocked_range<std::size_t>& r) {
            Query q = base;
            for (std::size_t i = r.begin(); i != r.end(); ++i) {
                q.x = xy[i].x(), q.y = xy[i].y();
                out[i] = std::max(floor, index_->drop(q));
            }
        });
        if (progress) progress->report(static_cast<double>(b1) / static_cast<double>(xy.size()), "drop-cutter");
    }
}

std::vector<double> DropCutter::dropGrid(const Cutter& cutter, double x0, double y0, double step, int nx, int ny,
                                         double floor, core::Progress* progress) const
{
    if (nx < 1 || ny < 1)
        throw core::UsageError("drop-cutter grid: nx and ny must be >= 1, got " + std::to_string(nx) + " x " +
                               std::to_string(ny));
    if (!(step > 0.0) || !std::isfinite(step))
        throw core::UsageError("drop-cutter grid: step must be > 0 mm and finite, got " + num(step));
    if (!std::isfinite(x0) || !std::isfinite(y0))
        throw core::UsageError("drop-cutter grid: non-finite origin (" + num(x0) + ", " + num(y0) + ")");
    const Query base = makeQuery(cutter);
    std::vector<double> out(static_cast<std::size_t>(nx) * static_cast<std::size_t>(ny));
    const int rowsPerBlock = std::max(1, (1 << 15) / nx);
    for (int j0 = 0; j0 < ny; j0 += rowsPerBlock) {
        const int j1 = std::min(ny, j0 + rowsPerBlock);
        const std::size_t b0 = static_cast<std::size_t>(j0) * nx, b1 = static_cast<std::size_t>(j1) * nx;
        tbb::parallel_for(tbb::blocked_range<std::size_t>(b0, b1, 64), [&](const tbb::blocked_range<std::size_t>& r) {
            Query q = base;
            for (std::size_t k = r.begin(); k != r.end(); ++k) {
                const std::size_t i = k % static_cast<std::size_t>(nx), j = k / static_cast<std::size_t>(nx);
                q.x = x0 + static_cast<double>(i) * step, q.y = y0 + static_cast<double>(j) * step;
                out[k] = std::max(floor, index_->drop(q));
            }
        });
        if (progress) progress->report(static_cast<double>(j1) / ny, "drop-cutter");
    }
    return out;
}

// ---------------------------------------------------------------------------------------
// Scallop stepover.

namespace {

/// Height above the surface of the cusp midway between two passes at +-x0 (mm), for a
/// cross-section circle of signed radius Rs (>0 convex, <0 concave), each pass dropped
/// exactly onto the circle. The surface point under the cusp is the circle's top
/// (convex) or bottom (concave), at z = 0.
double cuspHeight(const Query& q, double x0, double Rs)
{
    const double f = x0 <= q.a ? 0.0 : q.r - std::sqrt(std::max(0.0, q.r2 - (x0 - q.a) * (x0 - q.a)));
    if (Rs > 0.0) {
        // Convex, circle centre (0, -Rs): the corner nearer the top touches, its centre at
        // horizontal xc on the offset circle of radius Rs + r: zc = sqrt((Rs+r)^2 - xc^2) - Rs,
        // written without cancellation. The flat bridges the top when x0 <= a.
        if (x0 <= q.a) return 0.0;
        const double xc = x0 - q.a;
        const double A = Rs + q.r;
        const double zc = (2.0 * Rs * q.r + q.r2 - xc * xc) / (std::sqrt(std::max(0.0, A * A - xc * xc)) + Rs);
        return zc - q.r + f;
    }
    // Concave, circle centre (0, S): the outer corner touches, centre at x0 + a on the circle
    // of radius S - r: zc = S - sqrt((S - r)^2 - xc^2).
    const double S = -Rs;
    const double xc = x0 + q.a;
    const double B = S - q.r;
    const double zc = (2.0 * S * q.r - q.r2 + xc * xc) / (S + std::sqrt(std::max(0.0, B * B - xc * xc)));
    return zc - q.r + f;
}

} // namespace

double scallopStepover(const Cutter& cutter, double scallop, double surfaceRadius)
{
    const Query q = makeQuery(cutter);
    if (!std::isfinite(scallop) || !(scallop > 0.0))
        throw core::UsageError("scallop height must be > 0 mm and finite, got " + num(scallop));
    if (std::isnan(surfaceRadius) || surfaceRadius == 0.0 || surfaceRadius == -kInf)
        throw core::UsageError("surface radius must be non-zero (+infinity for a flat surface), got " +
                               num(surfaceRadius));
    const double D = cutter.diameter;
    const double h = scallop;
    if (surfaceRadius == kInf) {
        switch (q.shape) {
        case CutterShape::Flat: return D;
        case CutterShape::Ball: return h >= q.R ? D : 2.0 * std::sqrt(2.0 * q.R * h - h * h);
        case CutterShape::Bull: return h >= q.r ? D : 2.0 * q.a + 2.0 * std::sqrt(2.0 * q.r * h - h * h);
        }
    }
    if (surfaceRadius < 0.0 && -surfaceRadius <= q.R)
        throw core::UsageError("concave surface radius " + num(-surfaceRadius) +
                               " mm must exceed the cutter radius " + num(q.R) + " mm");
    if (surfaceRadius > 0.0 && q.shape == CutterShape::Flat) return D;  // the bottom bridges the top
    // Half-stepover range: the cutter stays on the circle (concave: x0 + a <= S - r).
    const double xmax = surfaceRadius > 0.0 ? q.R : std::min(q.R, -surfaceRadius - q.R);
    const double h0 = cuspHeight(q, 0.0, surfaceRadius);
    if (h0 > h)
        throw core::UsageError("scallop " + num(h) + " mm is unreachable: the cutter leaves at least " + num(h0) +
                               " mm in a concave surface of radius " + num(-surfaceRadius) + " mm");
    if (cuspHeight(q, xmax, surfaceRadius) <= h) return 2.0 * xmax;
    // The cusp height increases with x0: bisection for the largest x0 with height <= h.
    double lo = 0.0, hi = xmax;
    for (int it = 0; it < 200 && hi - lo > 1e-16 * xmax; ++it) {
        const double mid = 0.5 * (lo + hi);
        if (mid <= lo || mid >= hi) break;
        (cuspHeight(q, mid, surfaceRadius) <= h ? lo : hi) = mid;
    }
    return 2.0 * lo;
}

} // namespace fresa::cam
