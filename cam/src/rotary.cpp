// SPDX-License-Identifier: GPL-3.0-or-later
// Continuous rotary finishing (rotary.hpp): per-angle drop-cutter indexes and the spiral.
#include "fresa/cam/rotary.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <iterator>
#include <numbers>
#include <span>
#include <string>

namespace fresa::cam {

namespace {

using core::Vec3;
constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();

/// Distance from the origin to the triangle (a, b, c) of the plane (exact).
double distanceToOrigin2d(const Eigen::Vector2d& a, const Eigen::Vector2d& b, const Eigen::Vector2d& c)
{
    const auto cross = [](const Eigen::Vector2d& u, const Eigen::Vector2d& v) { return u.x() * v.y() - u.y() * v.x(); };
    const double d1 = cross(b - a, -a), d2 = cross(c - b, -b), d3 = cross(a - c, -c);
    const bool neg = d1 < 0 || d2 < 0 || d3 < 0, pos = d1 > 0 || d2 > 0 || d3 > 0;
    if (!(neg && pos)) return 0.0; // inside (or degenerate through it)
    const auto seg = [](const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
        const Eigen::Vector2d d = q - p;
        const double len2 = d.squaredNorm();
        const double t = len2 > 0 ? std::clamp(-p.dot(d) / len2, 0.0, 1.0) : 0.0;
        return (p + t * d).norm();
    };
    return std::min({seg(a, b), seg(b, c), seg(c, a)});
}

Vec3 turn(const Vec3& p, double c, double s) { return {p.x(), c * p.y() - s * p.z(), s * p.y() + c * p.z()}; }

} // namespace

RadialDrop::RadialDrop(const core::Mesh& mesh, double reach, int anglesPerTurn) : reach_(reach), n_(anglesPerTurn)
{
    mesh.validate("rotary target");
    if (!(reach > 0) || !std::isfinite(reach)) throw core::UsageError("radial drop: reach must be > 0 mm");
    if (anglesPerTurn < 8 || anglesPerTurn > 1000000)
        throw core::UsageError("radial drop: angles per turn must be 8..1000000, got " + std::to_string(anglesPerTurn));
    const auto tri = mesh.triangles();
    corners_.reserve(tri.size());
    for (const auto& t : tri) corners_.push_back({mesh.vertices[t[0]], mesh.vertices[t[1]], mesh.vertices[t[2]]});

    // Each triangle's angles: the A at which some point of it is within `reach` of the
    // half-plane y' = 0, z' > 0 over which the tool stands. A point at polar angle phi
    // (atan2(z, y)) and radius rho is at phi + A after the turn; it is within reach of the
    // plane y' = 0 when |rho cos(phi + A)| <= reach, i.e. phi + A within asin(reach / rho)
    // of 90 deg (points on the far side, phi + A near 270 deg, lie below the axis: the
    // drop from above meets the near side first, and the holder bound keeps the tip off it).
    const double step = 2 * kPi / n_;
    std::vector<std::array<int, 2>> range(tri.size()); // {first index, count}; count n_ = all
    for (std::size_t t = 0; t < tri.size(); ++t) {
        std::array<Eigen::Vector2d, 3> q;
        for (int k = 0; k < 3; ++k) {
            const Vec3& v = mesh.vertices[tri[t][static_cast<std::size_t>(k)]];
            q[static_cast<std::size_t>(k)] = {v.y(), v.z()};
        }
        const double rhoMin = distanceToOrigin2d(q[0], q[1], q[2]);
        if (rhoMin <= reach) {
            range[t] = {0, n_};
            continue;
        }
        const double phi0 = std::atan2(q[0].y(), q[0].x());
        double lo = 0, hi = 0; // relative to phi0, unwrapped
        for (int k = 1; k < 3; ++k) {
            double d = std::atan2(q[static_cast<std::size_t>(k)].y(), q[static_cast<std::size_t>(k)].x()) - phi0;
            while (d > kPi) d -= 2 * kPi;
            while (d <= -kPi) d += 2 * kPi;
            lo = std::min(lo, d);
            hi = std::max(hi, d);
        }
        // The edges between vertices sweep the angles between them (the triangle does not
        // contain the axis: rhoMin > 0), so [lo, hi] is its angular extent.
        const double w = std::asin(std::min(1.0, reach / rhoMin)) + 1e-9;
        // A in [pi/2 - phiMax - w, pi/2 - phiMin + w].
        const double aLo = kPi / 2 - (phi0 + hi) - w, aHi = kPi / 2 - (phi0 + lo) + w;
        const int first = static_cast<int>(std::ceil(aLo / step));
        const int last = static_cast<int>(std::floor(aHi / step));
        const int count = std::min(n_, std::max(0, last - first + 1));
        range[t] = {((first % n_) + n_) % n_, count};
    }
    std::vector<std::size_t> count(static_cast<std::size_t>(n_) + 1, 0);
    for (const auto& r : range)
        for (int i = 0; i < r[1]; ++i) ++count[static_cast<std::size_t>((r[0] + i) % n_) + 1];
    for (int j = 0; j < n_; ++j) count[static_cast<std::size_t>(j) + 1] += count[static_cast<std::size_t>(j)];
    start_ = count;
    members_.resize(start_.back());
    std::vector<std::size_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t t = 0; t < range.size(); ++t)
        for (int i = 0; i < range[t][1]; ++i)
            members_[fill[static_cast<std::size_t>((range[t][0] + i) % n_)]++] = static_cast<std::uint32_t>(t);
}

double RadialDrop::angleDeg(int j) const { return 360.0 * j / n_; }

std::size_t RadialDrop::triangleCount(int j) const
{
    return start_[static_cast<std::size_t>(j) + 1] - start_[static_cast<std::size_t>(j)];
}

DropCutter RadialDrop::build(const std::vector<std::uint32_t>& members, double a) const
{
    const double c = std::cos(a), s = std::sin(a);
    core::Mesh m;
    m.vertices.reserve(3 * members.size());
    for (const auto t : members) {
        const TriangleCorners& tc = corners_[t];
        const auto i0 = m.addVertex(turn(tc.a, c, s));
        const auto i1 = m.addVertex(turn(tc.b, c, s));
        const auto i2 = m.addVertex(turn(tc.c, c, s));
        m.addTriangle(i0, i1, i2);
    }
    return DropCutter(m);
}

std::span<const std::uint32_t> RadialDrop::membersOf(int j) const
{
    if (j < 0 || j >= n_)
        throw core::UsageError("radial drop: angle index " + std::to_string(j) + " is not in 0.." + std::to_string(n_ - 1));
    const std::size_t b = start_[static_cast<std::size_t>(j)], e = start_[static_cast<std::size_t>(j) + 1];
    return {members_.data() + b, e - b};
}

std::vector<std::uint32_t> RadialDrop::membersBetween(int j) const
{
    const auto m1 = membersOf(j), m2 = membersOf((j + 1) % n_);
    std::vector<std::uint32_t> members;
    members.reserve(m1.size() + m2.size());
    std::set_union(m1.begin(), m1.end(), m2.begin(), m2.end(), std::back_inserter(members)); // both lists are sorted
    return members;
}

DropCutter RadialDrop::at(int j) const
{
    const auto m = membersOf(j);
    return build(std::vector<std::uint32_t>(m.begin(), m.end()), 2 * kPi * j / n_);
}

DropCutter RadialDrop::between(int j, double frac) const { return build(membersBetween(j), 2 * kPi * (j + frac) / n_); }

// The angle is formed exactly as at() and between() form it, so the turned vertices are the
// same numbers.
LineDropCutter RadialDrop::lineAt(int j, std::span<const double> xs) const
{
    const double a = 2 * kPi * j / n_;
    return LineDropCutter(corners_, membersOf(j), std::cos(a), std::sin(a), reach_, xs);
}

LineDropCutter RadialDrop::lineBetween(int j, double frac, std::span<const double> xs) const
{
    const double a = 2 * kPi * (j + frac) / n_;
    return LineDropCutter(corners_, membersBetween(j), std::cos(a), std::sin(a), reach_, xs);
}

const core::ParamTable<RotaryParams>& rotaryParamTable()
{
    static const core::ParamTable<RotaryParams> t{
        {"rotary-scallop", &RotaryParams::scallop, "mm", 0.001, 1.0,
         "scallop height the rotary spiral leaves: sets how far X advances per turn"},
        {"rotary-sample-step", &RotaryParams::sampleStep, "mm", 0.01, 5.0,
         "arc length between the spiral's samples at the largest radius"},
        {"rotary-tolerance", &RotaryParams::tolerance, "mm", 0.0, 0.1,
         "samples whose height is linear within this are merged into one move"},
    };
    return t;
}

RotaryResult runRotaryFinishing(const RotaryInput& in, const RotaryParams& params, core::Progress& progress)
{
    rotaryParamTable().validate(params, "rotary finishing");
    if (in.target == nullptr) throw core::UsageError("rotary finishing: no target mesh");
    validateCutter(in.cutter);
    if (!(in.x0 < in.x1) || !std::isfinite(in.x0) || !std::isfinite(in.x1))
        throw core::UsageError("rotary finishing: the X range is empty");
    if (!(in.outerRadius > 0) || !(in.clearanceZ > in.outerRadius))
        throw core::UsageError("rotary finishing: the clearance must lie above the outer radius");

    RotaryResult r;
    const double R = in.cutter.diameter / 2;
    r.stepover = scallopStepover(in.cutter, params.scallop);
    r.turns = std::max(1, static_cast<int>(std::ceil((in.x1 - in.x0) / r.stepover - 1e-9)));
    r.stepover = (in.x1 - in.x0) / r.turns;
    double targetReach = R;
    for (const auto& p : in.above) targetReach = std::max(targetReach, p.cutter.diameter / 2);
    const double shankD = std::max(in.shankDiameter, in.cutter.diameter);
    // The angle step: the sample step at the outer radius, and at most 2 reach there
    // (RadialDrop::between needs it; material beyond the outer radius only makes the
    // triangles' windows wider).
    const double step = std::min(params.sampleStep, 2 * R);
    const int n = std::clamp(static_cast<int>(std::ceil(2 * kPi * in.outerRadius / step)), 8, 100000);
    r.anglesPerTurn = n;
    const Cutter shankDisc = flatCutter(shankD);
    progress.report(0.0, "rotary: indexing");
    const RadialDrop target(*in.target, targetReach + 1e-6, n);
    std::unique_ptr<RadialDrop> rest;
    if (in.rest != nullptr && !in.rest->empty()) rest = std::make_unique<RadialDrop>(*in.rest, shankD / 2 + 1e-6, n);

    // The holder bound: the holder's bottom (stickout above the tip) stays above the
    // highest material within its radius along X, at any angle.
    const double holderR = in.holderDiameter / 2;
    const core::Mesh& highest = in.rest != nullptr && !in.rest->empty() ? *in.rest : *in.target;
    const double binW = 0.5;
    const double bx0 = in.x0 - holderR - binW;
    const int bins = static_cast<int>(std::ceil((in.x1 - in.x0 + 2 * holderR + 2 * binW) / binW)) + 1;
    std::vector<double> radiusIn(static_cast<std::size_t>(bins), 0.0);
    for (const auto& t : highest.triangles()) {
        double xlo = kInf, xhi = -kInf, rho = 0;
        for (auto i : t) {
            const Vec3& v = highest.vertices[i];
            xlo = std::min(xlo, v.x());
            xhi = std::max(xhi, v.x());
            rho = std::max(rho, std::hypot(v.y(), v.z()));
        }
        const int b0 = std::max(0, static_cast<int>(std::floor((xlo - bx0) / binW)));
        const int b1 = std::min(bins - 1, static_cast<int>(std::floor((xhi - bx0) / binW)));
        for (int b = b0; b <= b1; ++b) radiusIn[static_cast<std::size_t>(b)] = std::max(radiusIn[static_cast<std::size_t>(b)], rho);
    }
    const auto holderFloor = [&](double x) {
        const int b0 = std::max(0, static_cast<int>(std::floor((x - holderR - bx0) / binW)));
        const int b1 = std::min(bins - 1, static_cast<int>(std::floor((x + holderR - bx0) / binW)));
        double m = 0;
        for (int b = b0; b <= b1; ++b) m = std::max(m, radiusIn[static_cast<std::size_t>(b)]);
        return m - in.stickout;
    };

    // Samples: k = t n + j, t = 0..turns (the last turn closes at x1), A = 360 k / n.
    const std::size_t total = static_cast<std::size_t>(r.turns) * n + 1;
    std::vector<double> tip(total, 0.0);
    const auto xOf = [&](double k) { return in.x0 + (in.x1 - in.x0) * k / double(total - 1); };
    // Every query of one angle lies on y = 0 of the turned frame: line indexes (the same
    // answers as a DropCutter per angle, bit for bit, without building a 2-D grid).
    const auto tipAt = [&](LineDropCutter& dt, LineDropCutter* dr, double x) {
        double z = std::max(in.floor, holderFloor(x));
        z = std::max(z, dt.drop(in.cutter, x, z));
        for (const auto& p : in.above) z = std::max(z, dt.drop(p.cutter, x, z + p.offset) - p.offset);
        if (dr) z = std::max(z, dr->drop(shankDisc, x, -kInf) - in.fluteLength);
        return z;
    };
    const int block = 64;
    for (int j0 = 0; j0 < n; j0 += block) {
        const int j1 = std::min(n, j0 + block);
        tbb::parallel_for(j0, j1, [&](int j) {
            LineDropCutter dt = target.lineAt(j);
            std::unique_ptr<LineDropCutter> dr;
            if (rest) dr = std::make_unique<LineDropCutter>(rest->lineAt(j));
            for (std::size_t k = static_cast<std::size_t>(j); k < total; k += static_cast<std::size_t>(n))
                tip[k] = tipAt(dt, dr.get(), xOf(double(k)));
        });
        progress.report(0.05 + 0.75 * double(j1) / n, "rotary: drop-cutter");
    }

    // Refinement where the heights bend down between samples (see the top of rotary.hpp).
    std::vector<char> refine(total, 0); // interval k .. k+1
    for (std::size_t k = 1; k + 1 < total; ++k)
        if (tip[k] - 0.5 * (tip[k - 1] + tip[k + 1]) > 0.25 * params.tolerance) refine[k - 1] = refine[k] = 1;
    std::vector<std::vector<std::size_t>> byAngle(static_cast<std::size_t>(n));
    for (std::size_t k = 0; k + 1 < total; ++k)
        if (refine[k]) byAngle[k % static_cast<std::size_t>(n)].push_back(k);
    std::vector<std::array<double, 3>> sub(total, {0, 0, 0}); // tips at k + 1/4, 1/2, 3/4
    std::vector<int> flagged;
    for (int j = 0; j < n; ++j)
        if (!byAngle[static_cast<std::size_t>(j)].empty()) flagged.push_back(j);
    tbb::parallel_for(std::size_t(0), flagged.size(), [&](std::size_t fi) {
        const int j = flagged[fi];
        const auto& ks = byAngle[static_cast<std::size_t>(j)];
        std::vector<double> xs(ks.size());
        for (int q = 1; q <= 3; ++q) {
            // Only the triangles near these X (ascending with k) are turned and indexed.
            for (std::size_t i = 0; i < ks.size(); ++i) xs[i] = xOf(double(ks[i]) + q / 4.0);
            LineDropCutter dt = target.lineBetween(j, q / 4.0, xs);
            std::unique_ptr<LineDropCutter> dr;
            if (rest) dr = std::make_unique<LineDropCutter>(rest->lineBetween(j, q / 4.0, xs));
            for (std::size_t i = 0; i < ks.size(); ++i)
                sub[ks[i]][static_cast<std::size_t>(q - 1)] = tipAt(dt, dr.get(), xs[i]);
        }
    });
    progress.report(0.9, "rotary: refinement");
    std::size_t extra = 0;
    for (const char f : refine) extra += f ? 3 : 0;
    r.samples = total + extra;
    r.minTip = *std::min_element(tip.begin(), tip.end());
    r.maxTip = *std::max_element(tip.begin(), tip.end());
    if (r.maxTip > in.clearanceZ - 0.5)
        r.warnings.push_back("rotary finishing: the tool rides up to radius " + std::to_string(r.maxTip) +
                             " mm, near the clearance; the material there is higher than the stock radius");

    // The path: the samples in order (refined intervals with their quarter steps), merged
    // where the height is linear in the sample parameter u within the tolerance.
    std::vector<std::pair<double, double>> seq; // (u, tip), X and A linear in u
    seq.reserve(total + extra);
    for (std::size_t k = 0; k < total; ++k) {
        seq.emplace_back(double(k), tip[k]);
        if (k + 1 < total && refine[k])
            for (int q = 0; q < 3; ++q) seq.emplace_back(double(k) + (q + 1) / 4.0, sub[k][static_cast<std::size_t>(q)]);
    }
    for (const auto& [u, z] : seq) {
        r.minTip = std::min(r.minTip, z);
        r.maxTip = std::max(r.maxTip, z);
    }
    const auto aOf = [&](double u) { return 360.0 * u / n; };
    r.path.add(MoveKind::Rapid, {in.x0, 0.0, in.clearanceZ}, 0.0);
    r.path.add(MoveKind::Ramp, {in.x0, 0.0, seq[0].second}, 0.0);
    std::size_t from = 0;
    for (std::size_t i = 1; i < seq.size(); ++i) {
        // Extend the run from..i+1 while every sample between stays on the line.
        if (i + 1 < seq.size()) {
            bool linear = true;
            const double u0 = seq[from].first, z0 = seq[from].second, u1 = seq[i + 1].first, z1 = seq[i + 1].second;
            for (std::size_t m = from + 1; m <= i && linear; ++m) {
                const double t = (seq[m].first - u0) / (u1 - u0);
                // The line may pass above a sample by the tolerance, below it by half of
                // it (the chord of a convex surface cuts in by its sag; the quarter-step
                // refinement keeps what lies between samples within a few tenths of a um).
                const double dz = z0 + t * (z1 - z0) - seq[m].second;
                linear = dz >= -0.5 * params.tolerance && dz <= params.tolerance;
            }
            // Keep moves short enough that the helix chord stays close to the arc (a move
            // spans at most 10 degrees of A).
            if (linear && aOf(u1) - aOf(u0) <= 10.0 + 1e-9) continue;
        }
        r.path.add(MoveKind::Cut, {xOf(seq[i].first), 0.0, seq[i].second}, aOf(seq[i].first));
        from = i;
        if ((i & 8191) == 0) progress.check();
    }
    r.path.add(MoveKind::Rapid, {in.x1, 0.0, in.clearanceZ}, aOf(double(total - 1)));
    r.tips = std::move(tip);
    progress.report(1.0, "rotary");
    return r;
}

} // namespace fresa::cam
