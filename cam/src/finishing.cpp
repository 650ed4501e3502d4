// Fresa — raster finishing of one chart by drop-cutter (see finishing.hpp).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/finishing.hpp"

#include "fresa/core/error.hpp"

#include <Eigen/Eigenvalues>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <numbers>

namespace fresa::cam {

const core::ParamTable<FinishingParams>& finishingParamTable()
{
    static const core::ParamTable<FinishingParams> table{
        {"scallop", &FinishingParams::scallop, "mm", 0.0005, 1.0,
         "scallop height left between finishing passes; sets the stepover"},
        {"finish-sample-step", &FinishingParams::sampleStep, "mm", 0.005, 5.0,
         "distance between drop-cutter samples along a finishing pass"},
        {"finish-tolerance", &FinishingParams::tolerance, "mm", 0.0, 0.1,
         "chord tolerance when collinear finishing samples are merged into one move"},
        {"link-clearance", &FinishingParams::linkClearance, "mm", 0.01, 50.0,
         "height of finishing links above the local stock"},
        {"max-link", &FinishingParams::maxLinkDistance, "mm", 0.01, 1000.0,
         "finishing links longer than this go up to the clearance"},
        {"raster-angle", &FinishingParams::rasterAngleDeg, "deg", -1.0, 359.999,
         "finishing raster angle from the setup's X axis; -1 chooses it per chart"}};
    return table;
}

long long GridMask::cellOf(double x, double y) const
{
    const double fi = std::floor((x - x0) / cell + 0.5);
    const double fj = std::floor((y - y0) / cell + 0.5);
    if (!(fi >= 0 && fj >= 0 && fi < nx && fj < ny)) return -1;
    return static_cast<long long>(fj) * nx + static_cast<long long>(fi);
}

bool GridMask::at(double x, double y) const
{
    const long long c = cellOf(x, y);
    return c >= 0 && on[static_cast<std::size_t>(c)] != 0;
}

std::size_t GridMask::count() const
{
    return static_cast<std::size_t>(std::count_if(on.begin(), on.end(), [](std::uint8_t v) { return v != 0; }));
}

double principalRasterAngle(double covXX, double covXY, double covYY)
{
    const double trace = covXX + covYY;
    if (!(trace > 0) || !std::isfinite(trace)) return 0.0;
    Eigen::Matrix2d c;
    c << covXX, covXY, covXY, covYY;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(c);
    const double l0 = eig.eigenvalues()(0), l1 = eig.eigenvalues()(1);
    // Nearly isotropic footprint: any angle is as good; X keeps the program simple.
    if (l1 - l0 < 1e-3 * trace) return 0.0;
    const Eigen::Vector2d d = eig.eigenvectors().col(1);
    double deg = std::atan2(d.y(), d.x()) * 180.0 / std::numbers::pi;
    deg = std::round(deg);
    deg = std::fmod(deg, 180.0);
    if (deg < 0) deg += 180.0;
    if (deg >= 180.0) deg -= 180.0;
    return deg;
}

namespace {

double gridAt(const HeightGrid& g, double x, double y);

/// Sliding extremum of width 2w+1 over n values at stride `stride` (van Herk / Gil-Werman).
template <class Better>
void slide(double* v, int n, int stride, int w, Better better, std::vector<double>& f, std::vector<double>& b)
{
    const int k = 2 * w + 1;
    f.assign(static_cast<std::size_t>(n), 0.0);
    b.assign(static_cast<std::size_t>(n), 0.0);
    for (int i = 0; i < n; ++i) {
        const double x = v[static_cast<std::ptrdiff_t>(i) * stride];
        f[i] = (i % k == 0) ? x : better(f[i - 1], x);
    }
    for (int i = n - 1; i >= 0; --i) {
        const double x = v[static_cast<std::ptrdiff_t>(i) * stride];
        b[i] = (i == n - 1 || (i + 1) % k == 0) ? x : better(b[i + 1], x);
    }
    for (int i = 0; i < n; ++i) {
        const int lo = std::max(0, i - w), hi = std::min(n - 1, i + w);
        v[static_cast<std::ptrdiff_t>(i) * stride] = better(b[lo], f[hi]);
    }
}

/// Extremum over the disc of `radius` around each cell centre (cells whose centres lie in
/// the disc): for each row offset dj the disc spans |di| <= w(dj); the rows are filtered
/// once per distinct half-width, then combined over the offsets.
template <class Better>
HeightGrid filter2(const HeightGrid& g, double radius, Better better)
{
    HeightGrid out = g;
    if (g.nx <= 0 || g.ny <= 0) return out;
    const int r = std::max(0, static_cast<int>(std::floor(radius / g.cell + 1e-9)));
    std::vector<int> half(static_cast<std::size_t>(r) + 1);
    for (int dj = 0; dj <= r; ++dj) {
        const double q = radius / g.cell;
        half[static_cast<std::size_t>(dj)] = static_cast<int>(std::floor(std::sqrt(std::max(0.0, q * q - double(dj) * dj)) + 1e-9));
    }
    std::vector<int> widths(half.begin(), half.end());
    std::sort(widths.begin(), widths.end());
    widths.erase(std::unique(widths.begin(), widths.end()), widths.end());
    std::vector<std::vector<double>> rows(widths.size());
    std::vector<double> f, b;
    for (std::size_t k = 0; k < widths.size(); ++k) {
        rows[k] = g.z;
        for (int j = 0; j < g.ny; ++j) slide(rows[k].data() + static_cast<std::size_t>(j) * g.nx, g.nx, 1, widths[k], better, f, b);
    }
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            double m = g.z[static_cast<std::size_t>(j) * g.nx + i];
            for (int dj = -r; dj <= r; ++dj) {
                const int jj = j + dj;
                if (jj < 0 || jj >= g.ny) continue;
                const int w = half[static_cast<std::size_t>(std::abs(dj))];
                const std::size_t k = static_cast<std::size_t>(std::lower_bound(widths.begin(), widths.end(), w) - widths.begin());
                m = better(m, rows[k][static_cast<std::size_t>(jj) * g.nx + i]);
            }
            out.z[static_cast<std::size_t>(j) * g.nx + i] = m;
        }
    return out;
}

} // namespace

HeightGrid maxFilter(const HeightGrid& g, double radius)
{
    return filter2(g, radius, [](double a, double b) { return std::max(a, b); });
}

HeightGrid minFilter(const HeightGrid& g, double radius)
{
    return filter2(g, radius, [](double a, double b) { return std::min(a, b); });
}

HeightGrid toolClearanceFloor(const HeightGrid& top, const std::vector<std::pair<double, double>>& parts)
{
    HeightGrid out = top;
    std::fill(out.z.begin(), out.z.end(), -std::numeric_limits<double>::infinity());
    for (const auto& [diameter, height] : parts) {
        const HeightGrid m = maxFilter(top, diameter / 2);
        for (std::size_t i = 0; i < out.z.size(); ++i) out.z[i] = std::max(out.z[i], m.z[i] - height);
    }
    return out;
}

double dropTool(const FinishingInput& in, double x, double y)
{
    double z = in.target->drop(in.cutter, x, y, in.floorZ);
    for (const auto& part : in.above) z = std::max(z, in.target->drop(part.cutter, x, y, in.floorZ + part.offset) - part.offset);
    if (in.minTip.nx > 0) z = std::max(z, gridAt(in.minTip, x, y));
    return z;
}

namespace {

/// stockTop dilated by the cutter radius: the highest material any part of the cutter at
/// a cell centre can meet. -infinity stays where the whole disc is air.
HeightGrid dilate(const HeightGrid& g, double radius)
{
    HeightGrid out = g;
    if (g.nx <= 0 || g.ny <= 0) return out;
    const int r = static_cast<int>(std::ceil(radius / g.cell)) + 1;
    for (int j = 0; j < g.ny; ++j)
        for (int i = 0; i < g.nx; ++i) {
            double m = -std::numeric_limits<double>::infinity();
            for (int dj = -r; dj <= r; ++dj) {
                const int jj = j + dj;
                if (jj < 0 || jj >= g.ny) continue;
                for (int di = -r; di <= r; ++di) {
                    const int ii = i + di;
                    if (ii < 0 || ii >= g.nx) continue;
                    // The disc of `radius` around the centre touches cell (ii, jj) when the
                    // centres are within radius + half a cell diagonal.
                    const double dx = di * g.cell, dy = dj * g.cell;
                    if (std::sqrt(dx * dx + dy * dy) > radius + g.cell * 0.7072) continue;
                    m = std::max(m, g.z[static_cast<std::size_t>(jj) * g.nx + ii]);
                }
            }
            out.z[static_cast<std::size_t>(j) * g.nx + i] = m;
        }
    return out;
}

double gridAt(const HeightGrid& g, double x, double y)
{
    if (g.nx <= 0) return std::numeric_limits<double>::infinity();
    const double fi = std::floor((x - g.x0) / g.cell + 0.5);
    const double fj = std::floor((y - g.y0) / g.cell + 0.5);
    // Outside the grid there is no stock (the grid covers the stock's footprint).
    if (!(fi >= 0 && fj >= 0 && fi < g.nx && fj < g.ny)) return -std::numeric_limits<double>::infinity();
    return g.z[static_cast<std::size_t>(fj) * g.nx + static_cast<std::size_t>(fi)];
}

/// Greedy chord merge: keeps the fewest points such that every dropped sample lies within
/// `tol` of the chord that replaces it (windows of at most 256 samples).
std::vector<core::Vec3> simplify(const std::vector<core::Vec3>& pts, double tol)
{
    if (pts.size() <= 2 || tol <= 0) return pts;
    std::vector<core::Vec3> out;
    out.push_back(pts.front());
    std::size_t a = 0;
    while (a + 1 < pts.size()) {
        std::size_t e = a + 1;
        while (e + 1 < pts.size() && e + 1 - a <= 256) {
            const std::size_t cand = e + 1;
            const core::Vec3 d = pts[cand] - pts[a];
            const double len2 = d.squaredNorm();
            bool ok = true;
            for (std::size_t k = a + 1; k < cand && ok; ++k) {
                const core::Vec3 w = pts[k] - pts[a];
                const double t = len2 > 0 ? std::clamp(w.dot(d) / len2, 0.0, 1.0) : 0.0;
                // Within the tolerance, and never below the sample (that would gouge).
                const double dxy = d.head<2>().squaredNorm();
                const double s = dxy > 0 ? std::clamp(w.head<2>().dot(d.head<2>()) / dxy, 0.0, 1.0) : 0.0;
                ok = (w - t * d).norm() <= tol && pts[a].z() + s * d.z() >= pts[k].z() - 1e-6;
            }
            if (!ok) break;
            e = cand;
        }
        out.push_back(pts[e]);
        a = e;
    }
    return out;
}

/// Appends the points that must be inserted strictly between a and b (see the header).
void refineSegment(const FinishingInput& in, const core::Vec3& a, const core::Vec3& b, int depth, double minSplit,
                   std::vector<core::Vec3>& out)
{
    if (depth <= 0 || (b - a).head<2>().norm() <= minSplit) return;
    core::Vec3 m = (a + b) / 2;
    double zm = dropTool(in, m.x(), m.y());
    if (zm <= m.z() + 1e-4) {
        // The tool's height has cliffs where a shank or holder starts to clear something: a
        // steep chord whose midpoint height is far from the mean of its ends jumps there,
        // and the chord may leave the top of the cliff early on either side of the midpoint.
        // Bisect towards the jump (the half with the larger rise) and split where the chord
        // is below the tool's height.
        const double dz = b.z() - a.z();
        if (std::abs(dz) <= (b - a).head<2>().norm() || std::abs(zm - m.z()) <= 0.25 * std::abs(dz)) return;
        double t0 = 0, t1 = 1, tm = 0.5, h0 = a.z(), h1 = b.z(), hm = zm;
        bool split = false;
        for (int it = 0; it < 12 && !split; ++it) {
            if (std::abs(hm - h0) >= std::abs(h1 - hm)) { t1 = tm; h1 = hm; }
            else { t0 = tm; h0 = hm; }
            tm = (t0 + t1) / 2;
            const core::Vec3 q = a + tm * (b - a);
            hm = dropTool(in, q.x(), q.y());
            if (hm > q.z() + 1e-4) {
                m = q;
                zm = hm;
                split = true;
            }
        }
        if (!split) return;
    }
    const core::Vec3 mid(m.x(), m.y(), zm);
    refineSegment(in, a, mid, depth - 1, minSplit, out);
    out.push_back(mid);
    refineSegment(in, mid, b, depth - 1, minSplit, out);
}

struct Pass {
    int line = 0;
    int band = 0;  ///< top-down band (FinishingInput::clearanceParts)
    std::vector<core::Vec3> points;
};

} // namespace

FinishingResult runFinishing(const FinishingInput& input, const FinishingParams& params, core::Progress& progress)
{
    finishingParamTable().validate(params, "finishing");
    if (!input.target) throw core::InputError("finishing: no target mesh");
    validateCutter(input.cutter);
    for (const auto& part : input.above) {
        validateCutter(part.cutter);
        if (!(part.offset >= 0) || !std::isfinite(part.offset))
            throw core::UsageError("finishing: a tool part's offset above the tip must be a length >= 0");
    }
    if (input.region.nx < 0 || input.region.ny < 0 || !(input.region.cell > 0) ||
        input.region.on.size() != static_cast<std::size_t>(input.region.nx) * input.region.ny)
        throw core::InputError("finishing: the region mask is malformed");
    if (input.stockTop.nx > 0 &&
        input.stockTop.z.size() != static_cast<std::size_t>(input.stockTop.nx) * input.stockTop.ny)
        throw core::InputError("finishing: the stock-top grid is malformed");

    FinishingResult result;
    result.stepover = scallopStepover(input.cutter, params.scallop);
    result.rasterAngleDeg = params.rasterAngleDeg >= 0
                                ? params.rasterAngleDeg
                                : principalRasterAngle(input.covXX, input.covXY, input.covYY);
    const double th = result.rasterAngleDeg * std::numbers::pi / 180.0;
    const Eigen::Vector2d u(std::cos(th), std::sin(th)), v(-std::sin(th), std::cos(th));
    const GridMask& mask = input.region;
    const double R = input.cutter.diameter / 2;

    // Extent of the region along u (samples) and v (lines).
    double smin = std::numeric_limits<double>::infinity(), smax = -smin, tmin = smin, tmax = -smin;
    for (int j = 0; j < mask.ny; ++j)
        for (int i = 0; i < mask.nx; ++i) {
            if (!mask.on[static_cast<std::size_t>(j) * mask.nx + i]) continue;
            const Eigen::Vector2d p(mask.x0 + i * mask.cell, mask.y0 + j * mask.cell);
            smin = std::min(smin, p.dot(u));
            smax = std::max(smax, p.dot(u));
            tmin = std::min(tmin, p.dot(v));
            tmax = std::max(tmax, p.dot(v));
        }
    if (!(smin <= smax)) return result;  // empty region: nothing to finish
    progress.report(0.0, "finishing raster");
    const double half = mask.cell / 2;
    smin -= half; smax += half; tmin -= half; tmax += half;
    const int lines = std::max(1, static_cast<int>(std::ceil((tmax - tmin) / result.stepover - 1e-9)) + 1);
    const double t0 = (tmin + tmax) / 2 - (lines - 1) * result.stepover / 2;
    const int samplesPerLine = static_cast<int>(std::ceil((smax - smin) / params.sampleStep)) + 1;

    // All samples inside the region, in line order, dropped in one parallel batch.
    std::vector<Eigen::Vector2d> xy;
    std::vector<std::pair<int, int>> where;  // (line, sample)
    for (int k = 0; k < lines; ++k) {
        const double t = t0 + k * result.stepover;
        for (int s = 0; s < samplesPerLine; ++s) {
            const Eigen::Vector2d p = u * (smin + s * params.sampleStep) + v * t;
            if (!mask.at(p.x(), p.y())) continue;
            xy.push_back(p);
            where.emplace_back(k, s);
        }
    }
    std::vector<double> z(xy.size());
    core::SubProgress dropProgress(progress, 0.0, 0.9);
    input.target->drop(input.cutter, xy, input.floorZ, z, &dropProgress);
    for (const auto& part : input.above) {
        std::vector<double> zs(xy.size());
        input.target->drop(part.cutter, xy, input.floorZ + part.offset, zs, nullptr);
        for (std::size_t n = 0; n < z.size(); ++n) z[n] = std::max(z[n], zs[n] - part.offset);
    }
    if (input.minTip.nx > 0)
        for (std::size_t n = 0; n < z.size(); ++n) z[n] = std::max(z[n], gridAt(input.minTip, xy[n].x(), xy[n].y()));
    result.samples = xy.size();

    // A sample whose tip fell below the chart's surface has left the chart.
    if (!mask.low.empty() && mask.low.size() != mask.on.size())
        throw core::InputError("finishing: the region's height grid is malformed");
    auto onChart = [&](double x, double y, double zz) {
        const long long c = mask.cellOf(x, y);
        if (c < 0 || !mask.on[static_cast<std::size_t>(c)]) return false;
        return mask.low.empty() || zz >= static_cast<double>(mask.low[static_cast<std::size_t>(c)]) - input.wallDepth;
    };
    std::vector<char> keep(xy.size(), 1);
    for (std::size_t n = 0; n < xy.size(); ++n) keep[n] = onChart(xy[n].x(), xy[n].y(), z[n]);

    // Bands (see FinishingInput::clearanceParts). Without parts: one band, the tips as dropped.
    const HeightGrid& cs = input.clearanceStock;
    const bool banded = !input.clearanceParts.empty() && cs.nx > 0 && cs.ny > 0;
    if (banded && cs.z.size() != static_cast<std::size_t>(cs.nx) * cs.ny)
        throw core::InputError("finishing: the clearance-stock grid is malformed");
    double zHigh = -std::numeric_limits<double>::infinity(), zLow = std::numeric_limits<double>::infinity();
    for (std::size_t n = 0; n < z.size(); ++n)
        if (keep[n] && std::isfinite(z[n])) {
            zHigh = std::max(zHigh, z[n]);
            zLow = std::min(zLow, z[n]);
        }
    double depth = std::numeric_limits<double>::infinity();
    int bandCount = 1;
    if (banded && zHigh >= zLow) {
        double lowest = std::numeric_limits<double>::infinity();
        for (const auto& part : input.clearanceParts) {
            if (!(part.first > 0) || !(part.second >= 0) || !std::isfinite(part.first) || !std::isfinite(part.second))
                throw core::UsageError("finishing: a clearance part needs a diameter > 0 and a height >= 0 (mm)");
            lowest = std::min(lowest, part.second);
        }
        depth = std::max(0.25, lowest - std::max(0.5, 2 * cs.cell));
        bandCount = std::max(1, static_cast<int>(std::ceil((zHigh - zLow) / depth - 1e-9)));
    }
    result.bands = bandCount;
    // The cutter's lower surface above its tip at horizontal distance d (d <= R).
    const double rc = input.cutter.cornerRadius;
    auto profile = [&](double d) {
        const double flat = R - rc;
        if (d <= flat) return 0.0;
        const double e = std::min(d - flat, rc);
        return rc - std::sqrt(std::max(0.0, rc * rc - e * e));
    };
    HeightGrid stock = banded ? cs : HeightGrid{};
    // The target's top per cell (a needle's drop): a cell whose material bound comes within
    // finishedTolerance of it is finished, left to the exact test of `above`.
    std::vector<double> targetTop;
    if (banded) {
        targetTop = input.target->dropGrid(flatCutter(1e-3), stock.x0, stock.y0, stock.cell, stock.nx, stock.ny,
                                           -std::numeric_limits<double>::infinity());
        if (!(input.finishedTolerance >= 0) || !std::isfinite(input.finishedTolerance))
            throw core::UsageError("finishing: the finished tolerance must be a length >= 0 (mm)");
    }
    // The exact test keeps the parts `finishedTolerance` off the target sideways (their
    // diameter carries the margin): on a wall of slope s that is s times as much height.
    // The slope per cell is the smaller one-sided difference per axis, so that a cell at the
    // foot of a cliff counts as flat; at most 3 (72 deg).
    std::vector<double> finishedTol(targetTop.size(), input.finishedTolerance);
    if (banded) {
        auto topAt = [&](int i, int j) { return targetTop[static_cast<std::size_t>(j) * stock.nx + i]; };
        for (int j = 1; j + 1 < stock.ny; ++j)
            for (int i = 1; i + 1 < stock.nx; ++i) {
                const double zc = topAt(i, j);
                const double zs[4] = {topAt(i - 1, j), topAt(i + 1, j), topAt(i, j - 1), topAt(i, j + 1)};
                if (!std::isfinite(zc) || !std::all_of(zs, zs + 4, [](double v) { return std::isfinite(v); })) continue;
                const double sx = std::min(std::abs(zc - zs[0]), std::abs(zs[1] - zc)) / stock.cell;
                const double sy = std::min(std::abs(zc - zs[2]), std::abs(zs[3] - zc)) / stock.cell;
                finishedTol[static_cast<std::size_t>(j) * stock.nx + i] = input.finishedTolerance * std::clamp(std::hypot(sx, sy), 1.0, 3.0);
            }
    }
    auto finishedCell = [&](std::size_t c) { return stock.z[c] <= targetTop[c] + finishedTol[c]; };
    std::vector<double> prevTip(z.size(), std::numeric_limits<double>::infinity());
    // Per band, the input that dropTool sees: the same tool and target, and the band's
    // floor (its level, the clearance of the wider parts, the caller's minTip) as minTip.
    std::vector<FinishingInput> bandInput(static_cast<std::size_t>(bandCount));
    const double minSplit = params.sampleStep / 256;
    std::vector<Pass> passes;
    for (int k = 0; k < bandCount; ++k) {
        FinishingInput& bi = bandInput[static_cast<std::size_t>(k)];
        bi.target = input.target;
        bi.cutter = input.cutter;
        bi.above = input.above;
        bi.floorZ = input.floorZ;
        bi.minTip = input.minTip;
        const bool last = k + 1 == bandCount;
        if (banded) {
            const double level = last ? -std::numeric_limits<double>::infinity() : zHigh - (k + 1) * depth;
            // The finished cells hold the target (within a scallop), which `above` keeps
            // the parts off exactly; the floor is for the material still proud of it.
            HeightGrid proud = stock;
            for (std::size_t c = 0; c < proud.z.size(); ++c)
                if (finishedCell(c)) proud.z[c] = -std::numeric_limits<double>::infinity();
            bi.minTip = toolClearanceFloor(proud, input.clearanceParts);
            for (int j = 0; j < stock.ny; ++j)
                for (int i = 0; i < stock.nx; ++i) {
                    double& f = bi.minTip.z[static_cast<std::size_t>(j) * stock.nx + i];
                    f = std::max(f, level);
                    if (input.minTip.nx > 0) f = std::max(f, gridAt(input.minTip, stock.x0 + i * stock.cell, stock.y0 + j * stock.cell));
                }
        }
        std::vector<double> tip(z.size());
        std::vector<char> cut(z.size(), 0);
        const int reach = banded ? static_cast<int>(std::ceil(R / stock.cell)) : 0;
        // Calls f(cell index, distance) for the cells of `stock` whose centres lie under the
        // cutter centred at p.
        auto underCutter = [&](const core::Vec3& p, auto&& f) {
            const int ci = static_cast<int>(std::floor((p.x() - stock.x0) / stock.cell + 0.5));
            const int cj = static_cast<int>(std::floor((p.y() - stock.y0) / stock.cell + 0.5));
            for (int jj = cj - reach; jj <= cj + reach; ++jj)
                for (int ii = ci - reach; ii <= ci + reach; ++ii) {
                    if (ii < 0 || jj < 0 || ii >= stock.nx || jj >= stock.ny) continue;
                    const double d = std::hypot(stock.x0 + ii * stock.cell - p.x(), stock.y0 + jj * stock.cell - p.y());
                    if (d <= R) f(static_cast<std::size_t>(jj) * stock.nx + ii, d);
                }
        };
        tbb::parallel_for(std::size_t(0), z.size(), [&](std::size_t n) {
            tip[n] = banded ? std::max(z[n], gridAt(bi.minTip, xy[n].x(), xy[n].y())) : z[n];
            cut[n] = keep[n] && tip[n] < prevTip[n] - 1e-3;
            // A sample on the target (its final height) is cut in the first band that lets it
            // down. A sample a band holds above the target is cut only where there is
            // material above the cutter's surface: the bands above leave the deeper regions'
            // air alone.
            if (!banded || !cut[n] || tip[n] <= z[n] + 1e-9) return;
            bool material = false;
            underCutter(core::Vec3(xy[n].x(), xy[n].y(), tip[n]),
                        [&](std::size_t c, double d) { material = material || stock.z[c] > tip[n] + profile(d) + 1e-3; });
            cut[n] = material;
        });
        // Runs of consecutive cut samples on a line are passes.
        const std::size_t firstPass = passes.size();
        for (std::size_t n = 0; n < xy.size(); ++n) {
            if (!cut[n]) continue;
            const bool continues = n > 0 && cut[n - 1] && where[n].first == where[n - 1].first &&
                                   where[n].second == where[n - 1].second + 1;
            if (!continues) passes.push_back({where[n].first, k, {}});
            passes.back().points.emplace_back(xy[n].x(), xy[n].y(), tip[n]);
        }
        // Split segments whose straight line would cut a convex edge between two samples:
        // the points are then the path the cutter follows.
        tbb::parallel_for(firstPass, passes.size(), [&](std::size_t pi) {
            std::vector<core::Vec3>& pts = passes[pi].points;
            std::vector<core::Vec3> out;
            out.reserve(pts.size());
            for (std::size_t i = 0; i < pts.size(); ++i) {
                if (i > 0) refineSegment(bi, pts[i - 1], pts[i], 8, minSplit, out);
                out.push_back(pts[i]);
            }
            pts.swap(out);
        });
        if (!banded || last) continue;
        // The material after this band: under the cutter along each pass (walked in steps of
        // a fifth of the cell), at most the cutter's lower surface. The chord merge later may
        // lift a move by up to the tolerance: added to the bound.
        for (std::size_t n = 0; n < z.size(); ++n)
            if (cut[n]) prevTip[n] = tip[n];
        const double walk = stock.cell / 5;
        const double slack = params.tolerance + 1e-3;
        for (std::size_t pi = firstPass; pi < passes.size(); ++pi) {
            const std::vector<core::Vec3>& pts = passes[pi].points;
            for (std::size_t i = 0; i < pts.size(); ++i) {
                const int steps = i == 0 ? 0 : std::max(1, static_cast<int>(std::ceil((pts[i] - pts[i - 1]).head<2>().norm() / walk)));
                for (int t = i == 0 ? 0 : 1; t <= steps; ++t) {
                    const core::Vec3 p = i == 0 ? pts[0] : core::Vec3(pts[i - 1] + (pts[i] - pts[i - 1]) * (double(t) / steps));
                    underCutter(p, [&](std::size_t c, double d) { stock.z[c] = std::min(stock.z[c], p.z() + profile(d) + slack); });
                }
            }
        }
        progress.check();
    }
    // Zig-zag within each band: odd lines run backwards (their passes in reverse order,
    // each reversed). The bands follow each other from the top down.
    std::vector<Pass> ordered;
    ordered.reserve(passes.size());
    for (std::size_t a = 0; a < passes.size();) {
        std::size_t b = a;
        while (b < passes.size() && passes[b].line == passes[a].line && passes[b].band == passes[a].band) ++b;
        if (passes[a].line % 2 == 0) {
            for (std::size_t k = a; k < b; ++k) ordered.push_back(std::move(passes[k]));
        } else {
            for (std::size_t k = b; k-- > a;) {
                std::reverse(passes[k].points.begin(), passes[k].points.end());
                ordered.push_back(std::move(passes[k]));
            }
        }
        a = b;
    }
    progress.report(0.92, "finishing links");

    const HeightGrid top = dilate(input.stockTop, R);
    auto localSafe = [&](double x, double y) {
        const double s = gridAt(top, x, y);
        if (s == std::numeric_limits<double>::infinity()) return input.clearanceZ;
        return std::min(input.clearanceZ, std::max(s, input.floorZ) + params.linkClearance);
    };
    auto safeAlong = [&](const core::Vec3& a, const core::Vec3& b) {
        const double len = (b - a).head<2>().norm();
        const double step = input.stockTop.nx > 0 ? input.stockTop.cell / 2 : 1.0;
        const int n = std::max(1, static_cast<int>(std::ceil(len / step)));
        double m = std::max(a.z(), b.z());
        for (int i = 0; i <= n; ++i) {
            const core::Vec3 p = a + (b - a) * (double(i) / n);
            m = std::max(m, localSafe(p.x(), p.y()));
        }
        return std::min(m, input.clearanceZ);
    };

    Toolpath& path = result.path;
    bool first = true;
    core::Vec3 cur = core::Vec3::Zero();
    int prevLine = -1, prevBand = -1;
    for (const Pass& pass : ordered) {
        std::vector<core::Vec3> pts = simplify(pass.points, params.tolerance);
        const core::Vec3& q = pts.front();
        if (first) {
            path.add(MoveKind::Rapid, {q.x(), q.y(), input.clearanceZ});
            path.add(MoveKind::Rapid, {q.x(), q.y(), std::max(q.z(), localSafe(q.x(), q.y()))});
            path.add(MoveKind::Ramp, q);
            first = false;
        } else {
            const double dist = (q - cur).head<2>().norm();
            // Step to the next pass along the target (a cut: it can gouge nothing) when the
            // step stays on the chart; else a link.
            std::vector<core::Vec3> step;
            const FinishingInput& bi = bandInput[static_cast<std::size_t>(pass.band)];
            if (pass.band == prevBand && pass.line == prevLine + 1 && dist <= 2 * result.stepover + 2 * params.sampleStep) {
                const int n = std::max(1, static_cast<int>(std::ceil(dist / params.sampleStep)));
                step.push_back(cur);
                for (int i = 1; i <= n && !step.empty(); ++i) {
                    const core::Vec3 p = cur + (q - cur) * (double(i) / n);
                    const core::Vec3 next = i == n ? q : core::Vec3(p.x(), p.y(), dropTool(bi, p.x(), p.y()));
                    if (!onChart(next.x(), next.y(), next.z())) step.clear();
                    else {
                        refineSegment(bi, step.back(), next, 8, minSplit, step);
                        step.push_back(next);
                    }
                }
            }
            if (!step.empty()) {
                for (std::size_t i = 1; i < step.size(); ++i) path.add(MoveKind::Cut, step[i]);
            } else if (dist <= params.maxLinkDistance) {
                const double zl = safeAlong(cur, q);
                path.add(MoveKind::Link, {cur.x(), cur.y(), zl});
                path.add(MoveKind::Link, {q.x(), q.y(), zl});
                path.add(MoveKind::Ramp, q);
            } else {
                path.add(MoveKind::Link, {cur.x(), cur.y(), std::max(cur.z(), localSafe(cur.x(), cur.y()))});
                path.add(MoveKind::Rapid, {cur.x(), cur.y(), input.clearanceZ});
                path.add(MoveKind::Rapid, {q.x(), q.y(), input.clearanceZ});
                path.add(MoveKind::Rapid, {q.x(), q.y(), std::max(q.z(), localSafe(q.x(), q.y()))});
                path.add(MoveKind::Ramp, q);
            }
        }
        for (std::size_t i = 1; i < pts.size(); ++i) path.add(MoveKind::Cut, pts[i]);
        cur = pts.back();
        prevLine = pass.line;
        prevBand = pass.band;
        ++result.passes;
        progress.check();
    }
    if (!first) {
        path.add(MoveKind::Link, {cur.x(), cur.y(), std::max(cur.z(), localSafe(cur.x(), cur.y()))});
        path.add(MoveKind::Rapid, {cur.x(), cur.y(), input.clearanceZ});
    }
    result.cutLength = path.length(MoveKind::Cut);
    progress.report(1.0, "finishing raster");
    return result;
}

} // namespace fresa::cam
