// Fresa — tri-dexel stock: construction, exact per-ray tool sweeps, meshing, deviation.
// See fresa/cam/dexel_stock.hpp for the model, the frames and the classification rule.
//
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/dexel_stock.hpp"

#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_invoke.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <cmath>
#include <cstring>
#include <limits>
#include <numbers>
#include <string>
#include <unordered_map>
#include <utility>

namespace fresa::cam {

using core::Vec3;
using Interval = DexelStock::Interval;
using IntervalList = DexelStock::IntervalList;

// ---------------------------------------------------------------------------------------
// IntervalList

IntervalList::IntervalList(const IntervalList& o) { assign(o.data(), o.size_); }

IntervalList::IntervalList(IntervalList&& o) noexcept : size_(o.size_), cap_(o.cap_)
{
    if (o.cap_ > kInline) {
        heap_ = o.heap_;
        o.cap_ = kInline;
        o.size_ = 0;
    } else {
        std::memcpy(local_, o.local_, sizeof local_);
    }
}

IntervalList& IntervalList::operator=(const IntervalList& o)
{
    if (this != &o) assign(o.data(), o.size_);
    return *this;
}

IntervalList& IntervalList::operator=(IntervalList&& o) noexcept
{
    if (this == &o) return *this;
    if (cap_ > kInline) delete[] heap_;
    size_ = o.size_;
    cap_ = o.cap_;
    if (o.cap_ > kInline) {
        heap_ = o.heap_;
        o.cap_ = kInline;
        o.size_ = 0;
    } else {
        std::memcpy(local_, o.local_, sizeof local_);
    }
    return *this;
}

IntervalList::~IntervalList()
{
    if (cap_ > kInline) delete[] heap_;
}

void IntervalList::assign(const Interval* src, std::uint32_t n)
{
    if (n > cap_) {
        // Grow to the next power of two so that repeated splits stay amortised.
        std::uint32_t cap = kInline * 2;
        while (cap < n) cap *= 2;
        auto* mem = new Interval[cap];
        if (cap_ > kInline) delete[] heap_;
        heap_ = mem;
        cap_ = cap;
    }
    Interval* dst = cap_ > kInline ? heap_ : local_;
    if (n) std::memmove(dst, src, n * sizeof(Interval));
    size_ = n;
}

namespace {

constexpr double kPi = std::numbers::pi;

/// Rays per side of an occupancy brick (DexelStock::brickBits_).
constexpr int kBrick = 8;

/// Pieces shorter than this fraction of the resolution are dropped when a cut splits an
/// interval: float rounding of abutting cuts would otherwise leave slivers of ~1e-6 mm.
constexpr double kSliverFraction = 1e-3;

bool finite(const gcode::Vec4& v)
{
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.a);
}

/// Right-handed rotation by `angle` (radians) about +X.
Vec3 rotateX(const Vec3& p, double angle)
{
    const double c = std::cos(angle), s = std::sin(angle);
    return {p.x(), c * p.y() - s * p.z(), s * p.y() + c * p.z()};
}

/// Removes [t0, t1] from `list`; returns the removed length (mm). Only the first interval
/// it meets may keep a piece below t0 and only the last one a piece above t1, so the list
/// changes by at most two pieces in place of the intervals it meets.
double subtract(IntervalList& list, double t0, double t1, double minPiece)
{
    const Interval* b = list.begin();
    const Interval* e = list.end();
    const Interval* first = b;
    while (first != e && first->hi <= t0) ++first;
    if (first == e || first->lo >= t1) return 0.0;

    std::array<Interval, 2> pieces;
    int np = 0;
    double removed = 0.0;
    const Interval* it = first;
    for (; it != e && it->lo < t1; ++it) {
        const double lo = it->lo, hi = it->hi;
        double kept = 0.0;
        if (lo < t0) {
            const auto top = static_cast<float>(t0);
            if (top - lo >= minPiece) {
                pieces[static_cast<std::size_t>(np++)] = {it->lo, top};
                kept += top - lo;
            }
        }
        if (hi > t1) {
            const auto bottom = static_cast<float>(t1);
            if (hi - bottom >= minPiece) {
                pieces[static_cast<std::size_t>(np++)] = {bottom, it->hi};
                kept += hi - bottom;
            }
        }
        removed += std::max(0.0, (hi - lo) - kept);
    }
    const auto before = static_cast<std::size_t>(first - b);
    const auto after = static_cast<std::size_t>(e - it);
    // A cut that only grazes a piece's rounded end keeps the list as it is: no rewrite.
    if (it - first == np && std::equal(first, it, pieces.begin(), [](const Interval& x, const Interval& y) {
            return x.lo == y.lo && x.hi == y.hi;
        }))
        return removed;
    const std::size_t n = before + static_cast<std::size_t>(np) + after;
    // New list: [b, first), the pieces, [it, e). Small lists on the stack.
    constexpr std::size_t kStack = 32;
    if (n <= kStack) {
        std::array<Interval, kStack> out;
        std::copy(b, first, out.begin());
        for (int k = 0; k < np; ++k) out[before + static_cast<std::size_t>(k)] = pieces[static_cast<std::size_t>(k)];
        std::copy(it, e, out.begin() + static_cast<std::ptrdiff_t>(before + static_cast<std::size_t>(np)));
        list.assign(out.data(), static_cast<std::uint32_t>(n));
    } else {
        thread_local std::vector<Interval> scratch;
        scratch.assign(b, first);
        scratch.insert(scratch.end(), pieces.begin(), pieces.begin() + np);
        scratch.insert(scratch.end(), it, e);
        list.assign(scratch.data(), static_cast<std::uint32_t>(scratch.size()));
    }
    return removed;
}

/// Whether subtract(list, lo, hi, minPiece) leaves `list` as it is for every [lo, hi]
/// inside [t0, t1]: no material inside (t0, t1) but, at most, a piece ending at float(t0)
/// from below or one starting at float(t1) from above. Such a piece is what an earlier cut
/// with the same end left (the floor under a flat end, rounded up to float): subtract()
/// rounds any end in [t0, float(t0)) to the same float, so it keeps the piece as it is.
bool subtractIsNoOp(const IntervalList& list, double t0, double t1, double minPiece)
{
    for (const Interval& iv : list) {
        if (iv.hi <= t0) continue;
        if (iv.lo >= t1) return true;
        const double lo = iv.lo, hi = iv.hi;
        if (lo < t0 && iv.hi == static_cast<float>(t0) && hi - lo >= minPiece) continue;
        if (hi > t1 && iv.lo == static_cast<float>(t1) && hi - lo >= minPiece) continue;
        return false;
    }
    return true;
}

/// Whether any material interval of `list` meets the open range (t0, t1).
bool meets(const IntervalList& list, double t0, double t1)
{
    for (const Interval& iv : list) {
        if (iv.lo >= t1) return false;
        if (iv.hi > t0) return true;
    }
    return false;
}

/// Length of [t0, t1] inside the material of `list`.
double overlapLength(const IntervalList& list, double t0, double t1)
{
    double len = 0.0;
    for (const Interval& iv : list) {
        if (iv.hi <= t0) continue;
        if (iv.lo >= t1) break;
        len += std::min<double>(iv.hi, t1) - std::max<double>(iv.lo, t0);
    }
    return len;
}

bool containsPoint(const IntervalList& list, double t)
{
    for (const Interval& iv : list) {
        if (t < iv.lo) return false;
        if (t <= iv.hi) return true;
    }
    return false;
}

/// Signed distance along the ray from t to the nearest interval end: > 0 inside.
double signedRayDistance(const IntervalList& list, double t, double clamp)
{
    double best = clamp;
    bool inside = false;
    for (const Interval& iv : list) {
        if (t >= iv.lo && t <= iv.hi) inside = true;
        best = std::min({best, std::abs(t - iv.lo), std::abs(t - iv.hi)});
        if (iv.lo > t + clamp) break;
    }
    return inside ? best : -best;
}

// ---------------------------------------------------------------------------------------
// Swept primitives and their exact ray intervals. A ray of grid `d` is o + t e_d with
// o[d] = 0; t is the stock-frame coordinate along d.

struct Capsule {
    Vec3 c0 = Vec3::Zero(), c1 = Vec3::Zero();  ///< segment ends (centres of the ball), mm
    double r = 0.0;
};

/// Cylinder {q : 0 <= (q - base).axis <= height, |perp(q - base)| <= r} translated by
/// s * motion for s in [0, 1]. Its sweep is a Minkowski sum of two convex sets, so convex.
struct SweptCylinder {
    Vec3 base = Vec3::Zero(), axis = Vec3::UnitZ(), motion = Vec3::Zero();
    double r = 0.0, height = 0.0;
};

struct Span {
    double lo = std::numeric_limits<double>::infinity();
    double hi = -std::numeric_limits<double>::infinity();
    bool empty() const { return !(lo <= hi); }
    void add(double a, double b)
    {
        lo = std::min(lo, std::min(a, b));
        hi = std::max(hi, std::max(a, b));
    }
};

void raySphere(const Vec3& o, int d, const Vec3& c, double r, Span& span)
{
    const Vec3 oc = o - c;
    const double b = oc[d];
    const double disc = b * b - (oc.squaredNorm() - r * r);
    if (disc < 0) return;
    const double q = std::sqrt(disc);
    span.add(-b - q, -b + q);
}

/// The t where A t^2 + 2 B t + C <= 0 (A >= 0), as [ta, tb]: the side of a capsule seen
/// along a line. `flat` (A negligible): every t when C <= 0. False when there is none.
bool capsuleSideRoots(double A, double B, double C, bool flat, double& ta, double& tb)
{
    if (flat) {
        if (C > 0) return false;
        ta = -std::numeric_limits<double>::infinity();
        tb = std::numeric_limits<double>::infinity();
        return true;
    }
    const double disc = B * B - A * C;
    if (disc < 0) return false;
    const double q = std::sqrt(disc);
    ta = (-B - q) / A;
    tb = (-B + q) / A;
    return true;
}

Span rayCapsule(const Vec3& o, int d, const Capsule& cap)
{
    Span span;
    raySphere(o, d, cap.c0, cap.r, span);
    raySphere(o, d, cap.c1, cap.r, span);
    const Vec3 w = cap.c1 - cap.c0;
    const double ww = w.squaredNorm();
    if (ww < 1e-18) return span;
    const Vec3 m = o - cap.c0;
    const double mw = m.dot(w), wd = w[d];
    // Perpendicular parts (to w) of m and of the ray direction e_d.
    const Vec3 mP = m - (mw / ww) * w;
    Vec3 uP = -(wd / ww) * w;
    uP[d] += 1.0;
    const double A = uP.squaredNorm(), B = mP.dot(uP), C = mP.squaredNorm() - cap.r * cap.r;
    double ta, tb;
    if (!capsuleSideRoots(A, B, C, A < 1e-14, ta, tb)) return span;
    // Keep the part whose projection on the segment lies in [0, 1]: s(t) = (mw + t wd) / ww.
    if (std::abs(wd) < 1e-15) {
        const double s = mw / ww;
        if (s < 0 || s > 1) return span;
    } else {
        double s0 = (-mw) / wd, s1 = (ww - mw) / wd;
        if (s0 > s1) std::swap(s0, s1);
        ta = std::max(ta, s0);
        tb = std::min(tb, s1);
    }
    if (ta <= tb) span.add(ta, tb);
    return span;
}

/// Half-plane k0 + k1 t + k2 s >= 0 in the (t, s) plane.
struct HalfPlane {
    double k0, k1, k2;
    double eval(double t, double s) const { return k0 + k1 * t + k2 * s; }
};

struct Pt {
    double t, s;
};

/// A convex polygon of at most 12 vertices, on the stack (clip() runs millions of times
/// per program: no heap, no thread_local look-up).
struct Poly {
    std::array<Pt, 12> v;
    int n = 0;
    bool empty() const { return n == 0; }
    const Pt* begin() const { return v.data(); }
    const Pt* end() const { return v.data() + n; }
    std::size_t size() const { return static_cast<std::size_t>(n); }
    const Pt& operator[](std::size_t i) const { return v[i]; }
};

/// Clips a convex polygon by a half-plane, in place. Each clip adds at most one vertex:
/// 4 + 8 planes stay within 12.
void clip(Poly& poly, const HalfPlane& h)
{
    Poly out;
    const int n = poly.n;
    for (int i = 0; i < n; ++i) {
        const Pt& a = poly.v[i];
        const Pt& b = poly.v[i + 1 == n ? 0 : i + 1];
        const double ea = h.eval(a.t, a.s), eb = h.eval(b.t, b.s);
        if (ea >= 0 && out.n < 12) out.v[out.n++] = a;
        if ((ea >= 0) != (eb >= 0) && out.n < 12) {
            const double lambda = ea / (ea - eb);
            out.v[out.n++] = {a.t + lambda * (b.t - a.t), a.s + lambda * (b.s - a.s)};
        }
    }
    poly = out;
}

double r2_bound(double r, double height) { return r * r + 0.25 * height * height; }

/// A swept cylinder seen from the rays of one grid d (o + t e_d, o[d] = 0): everything
/// that does not depend on the ray is computed once per primitive and grid (a cut visits
/// hundreds to thousands of rays per primitive), with the same arithmetic as a per-ray
/// evaluation, so the intervals are the same to the bit.
///
/// span() is the ray interval, clipped to t in [tLo, tHi]. The inside is the projection on
/// t of the convex region {(t, s) : s in [0, 1], axial and radial constraints of
/// o + t e_d - s motion}. Its extremes in t lie at a vertex of the linear constraints'
/// polygon inside the radial ellipse, where an edge crosses the ellipse, or at the
/// ellipse's own t-extremes inside the polygon. When the ellipse degenerates (the ray or
/// the motion parallel to the axis, or both parallel in the axis' normal plane) the radial
/// constraint is a strip of two more half-planes. Two common cases have closed forms:
/// the ray along the axis with the motion across it (z-level moves seen by the grid of
/// the tool axis), and any ray with the motion across the axis (every level move, every
/// fixed-A move of a side setup: a line against a capsule in the axis' normal plane).
struct RayCylinder {
    enum class Kind { AlongAxis, AcrossMotion, General };
    SweptCylinder c;
    int d = 0;
    Kind kind = Kind::General;
    double ua = 0, da = 0, r2 = 0;
    Vec3 F = Vec3::Zero(), G = Vec3::Zero();
    // Cheap rejection: the sweep lies within r_b = sqrt(r^2 + (height/2)^2) of the
    // segment c0 + s motion traced by the cylinder's centre.
    Vec3 c0 = Vec3::Zero();
    double rb2 = 0, wd = 0, invDen = 1;
    bool useDen = false;
    bool unitUa = false, unitDd = false;  // divisions by exactly +-1 skipped (same bits)
    // AlongAxis: |G|^2. AcrossMotion: the line-capsule invariants (D = F, W = G).
    double gg = 0;
    double lcDd = 0, lcWw = 0, lcDw = 0, lcA = 0;
    Vec3 lcUP = Vec3::Zero();
    bool lcFlatA = false, lcFlatDw = false;
    // General.
    double fg = 0, phi = 0, gamma = 0, qaE = 0;
    bool degenerate = false, nZero = false;
    Vec3 n = Vec3::Zero(), F2 = Vec3::Zero();

    RayCylinder() = default;
    RayCylinder(const SweptCylinder& cyl, int grid) : c(cyl), d(grid)
    {
        const Vec3& a = c.axis;
        ua = a[d];
        da = c.motion.dot(a);
        auto perp = [&](const Vec3& v) { return Vec3(v - v.dot(a) * a); };
        Vec3 u = Vec3::Zero();
        u[d] = 1.0;
        F = perp(u);
        G = perp(c.motion);
        r2 = c.r * c.r;
        c0 = c.base + 0.5 * c.height * a;
        rb2 = r2_bound(c.r, c.height);
        const Vec3& w = c.motion;
        const double ww = w.squaredNorm();
        wd = w[d];
        const double den = ww - wd * wd;
        useDen = den > 1e-12 * std::max(ww, 1.0);
        // The rejection only compares with a bound far outside the sweep: a reciprocal
        // (an ulp off the quotient) decides the same.
        if (useDen) invDen = 1.0 / den;
        unitUa = ua == 1.0 || ua == -1.0;
        const bool across = std::abs(da) <= 1e-12 * (c.motion.norm() + 1.0);
        if (std::abs(ua) > 1.0 - 1e-12 && across) {
            kind = Kind::AlongAxis;
            gg = G.squaredNorm();
        } else if (across) {
            kind = Kind::AcrossMotion;
            lcDd = F.squaredNorm();
            unitDd = lcDd == 1.0;
            lcWw = G.squaredNorm();
            lcDw = F.dot(G);
            if (lcWw >= 1e-18) {
                lcUP = F - (lcDw / lcWw) * G;
                lcA = lcUP.squaredNorm();
                lcFlatA = lcA < 1e-14 * std::max(lcDd, 1e-30);
                lcFlatDw = std::abs(lcDw) < 1e-15 * std::sqrt(lcWw * std::max(lcDd, 1e-30));
            }
        } else {
            kind = Kind::General;
            const double ff = F.squaredNorm();
            fg = F.dot(G);
            gg = G.squaredNorm();
            const double det = ff * gg - fg * fg;
            constexpr double tiny = 1e-18;
            degenerate = ff < tiny || gg < tiny || det <= 1e-10 * ff * gg;
            if (degenerate) {
                if (ff >= gg && ff >= tiny) n = F / std::sqrt(ff);
                else if (gg >= tiny) n = G / std::sqrt(gg);
                else nZero = true;
                if (!nZero) {
                    phi = F.dot(n);
                    gamma = G.dot(n);
                }
            } else {
                F2 = F - (fg / gg) * G;
                qaE = F2.squaredNorm();
            }
        }
    }

    /// The t where |P + t F - s G| <= r for some s in [0, 1]: the line P + t F against the
    /// capsule of radius r around the segment [0, G]. The capsule is convex, so the answer
    /// is one interval: the hull of the two end spheres' and the side's intervals, each a
    /// quadratic root pair. F = 0 gives all t or none.
    Span lineCapsule(const Vec3& P) const
    {
        Span span;
        constexpr double inf = std::numeric_limits<double>::infinity();
        const Vec3& D = F;
        const Vec3& W = G;
        const double dd = lcDd;
        auto sphere = [&](const Vec3& m) {
            const double b = m.dot(D), cc = m.squaredNorm() - r2;
            if (dd < 1e-30) {
                if (cc <= 0) span.add(-inf, inf);
                return;
            }
            const double disc = b * b - dd * cc;
            if (disc < 0) return;
            const double q = std::sqrt(disc);
            if (unitDd) span.add(-b - q, -b + q);
            else span.add((-b - q) / dd, (-b + q) / dd);
        };
        sphere(P);
        const Vec3 PW = P - W;
        sphere(PW);
        const double ww = lcWw;
        if (ww < 1e-18) return span;
        const double pw = P.dot(W), dw = lcDw;
        const Vec3 mP = P - (pw / ww) * W;
        const Vec3& uP = lcUP;
        const double A = lcA, B = mP.dot(uP), C = mP.squaredNorm() - r2;
        double ta, tb;
        if (!capsuleSideRoots(A, B, C, lcFlatA, ta, tb)) return span;
        if (lcFlatDw) {
            const double sp = pw / ww;
            if (sp < 0 || sp > 1) return span;
        } else {
            double s0 = -pw / dw, s1 = (ww - pw) / dw;
            if (s0 > s1) std::swap(s0, s1);
            ta = std::max(ta, s0);
            tb = std::min(tb, s1);
        }
        if (ta <= tb) span.add(ta, tb);
        return span;
    }

    /// For the AlongAxis and AcrossMotion kinds, whose axial condition does not depend on
    /// s: the range [t0, t1] of t in [tLo, tHi] that meets it, with span()'s own
    /// arithmetic, so that span() lies inside it to the bit (false: the ray misses the slab,
    /// or the kind is General).
    bool axialSlab(const Vec3& o, double tLo, double tHi, double& t0, double& t1) const
    {
        if (kind == Kind::General) return false;
        const double ea = (o - c.base).dot(c.axis);
        if (kind == Kind::AlongAxis) {
            t0 = unitUa ? -ea * ua : -ea / ua;
            t1 = unitUa ? (c.height - ea) * ua : (c.height - ea) / ua;
            if (t0 > t1) std::swap(t0, t1);
            t0 = std::max(t0, tLo);
            t1 = std::min(t1, tHi);
            return t0 <= t1;
        }
        t0 = tLo;
        t1 = tHi;
        if (std::abs(ua) > 1e-15) {
            double a0 = -ea / ua, a1 = (c.height - ea) / ua;
            if (a0 > a1) std::swap(a0, a1);
            t0 = std::max(t0, a0);
            t1 = std::min(t1, a1);
        } else if (ea < 0 || ea > c.height) {
            return false;
        }
        return t0 <= t1;
    }

    /// The exact interval along the ray through o (o[d] = 0), clipped to [tLo, tHi].
    Span span(const Vec3& o, double tLo, double tHi) const
    {
        Span span;
        const Vec3& a = c.axis;
        {
            const Vec3& w = c.motion;
            const Vec3 m = o - c0;
            const double mw = m.dot(w), md = m[d];
            double sBest = 0.0;
            if (useDen) sBest = std::clamp((mw - wd * md) * invDen, 0.0, 1.0);
            const Vec3 q = m - sBest * w;  // from the segment point to the ray origin
            const double dist2 = q.squaredNorm() - q[d] * q[d];
            if (dist2 > rb2) return span;
        }
        const Vec3 e = o - c.base;
        const double ea = e.dot(a);
        const Vec3 E = e - e.dot(a) * a;
        if (kind == Kind::AlongAxis) {
            // The radial condition does not depend on t, the axial one not on s.
            const double sStar = gg > 0 ? std::clamp(E.dot(G) / gg, 0.0, 1.0) : 0.0;
            if ((E - sStar * G).squaredNorm() > r2) return span;
            double t0, t1;
            if (axialSlab(o, tLo, tHi, t0, t1)) span.add(t0, t1);
            return span;
        }
        if (kind == Kind::AcrossMotion) {
            // The axial condition 0 <= e.a + t u_a <= height does not depend on s.
            double t0, t1;
            if (!axialSlab(o, tLo, tHi, t0, t1)) return span;
            const Span rad = lineCapsule(E);
            t0 = std::max(t0, rad.lo);
            t1 = std::min(t1, rad.hi);
            if (t0 <= t1) span.add(t0, t1);
            return span;
        }
        Poly poly;
        poly.v[0] = {tLo, 0.0};
        poly.v[1] = {tHi, 0.0};
        poly.v[2] = {tHi, 1.0};
        poly.v[3] = {tLo, 1.0};
        poly.n = 4;
        std::array<HalfPlane, 8> planes;
        int nPlanes = 0;
        planes[nPlanes++] = {0.0, 0.0, 1.0};
        planes[nPlanes++] = {1.0, 0.0, -1.0};
        planes[nPlanes++] = {-tLo, 1.0, 0.0};
        planes[nPlanes++] = {tHi, -1.0, 0.0};
        planes[nPlanes++] = {ea, ua, -da};
        planes[nPlanes++] = {c.height - ea, -ua, da};
        auto inPolygon = [&](double t, double s) {
            for (int i = 0; i < nPlanes; ++i) {
                const HalfPlane& h = planes[i];
                const double scale = std::abs(h.k0) + std::abs(h.k1 * t) + std::abs(h.k2 * s) + 1.0;
                if (h.eval(t, s) < -1e-12 * scale) return false;
            }
            return true;
        };
        // The ellipse's t-extremes (non-degenerate case): dQ/ds = 0 gives
        // s = (G.E + t fg) / gg. The region lies inside the ellipse, so an empty ellipse
        // means no interval, and when both extremes lie in the polygon they are the
        // interval (the vertices and edge crossings lie between them).
        double ge = 0, ext[2] = {0, 0}, extS[2] = {0, 0};
        bool extIn[2] = {false, false};
        if (!degenerate) {
            ge = G.dot(E);
            const Vec3 E2 = E - (ge / gg) * G;
            const double qa = qaE, qb = E2.dot(F2), qc = E2.squaredNorm() - r2;
            const double disc = qb * qb - qa * qc;
            if (qa > 1e-30) {
                if (disc < 0) return span;
                const double sq = std::sqrt(disc);
                ext[0] = (-qb - sq) / qa;
                ext[1] = (-qb + sq) / qa;
                for (int k = 0; k < 2; ++k) {
                    extS[k] = (ge + ext[k] * fg) / gg;
                    extIn[k] = inPolygon(ext[k], extS[k]);
                }
                if (extIn[0] && extIn[1]) {
                    span.add(ext[0], ext[0]);
                    span.add(ext[1], ext[1]);
                    return span;
                }
            }
        }
        clip(poly, planes[4]);
        clip(poly, planes[5]);
        if (poly.empty()) return span;

        if (degenerate) {
            // Degenerate radial constraint: |E + (phi t - gamma s) n|^2 <= r^2 along one n.
            if (nZero) {
                if (E.squaredNorm() > r2) return span;
            } else {
                const double eN = E.dot(n);
                const double ePerp2 = E.squaredNorm() - eN * eN;
                if (ePerp2 > r2) return span;
                const double w = std::sqrt(r2 - ePerp2);
                clip(poly, {eN + w, phi, -gamma});
                clip(poly, {w - eN, -phi, gamma});
            }
            for (const Pt& p : poly) span.add(p.t, p.t);
            return span;
        }

        const std::size_t np = poly.size();
        for (std::size_t i = 0; i < np; ++i) {
            const Pt& p0 = poly[i];
            const Pt& p1 = poly[(i + 1) % np];
            const Vec3 v0 = E + p0.t * F - p0.s * G;
            if (v0.squaredNorm() <= r2) span.add(p0.t, p0.t);
            const Vec3 v1 = (p1.t - p0.t) * F - (p1.s - p0.s) * G;
            const double qa = v1.squaredNorm(), qb = v0.dot(v1), qc = v0.squaredNorm() - r2;
            if (qa < 1e-30) continue;
            const double disc = qb * qb - qa * qc;
            if (disc < 0) continue;
            const double sq = std::sqrt(disc);
            for (double lambda : {(-qb - sq) / qa, (-qb + sq) / qa})
                if (lambda >= 0 && lambda <= 1) span.add(p0.t + lambda * (p1.t - p0.t), p0.t + lambda * (p1.t - p0.t));
        }
        // The ellipse's t-extremes inside the polygon.
        for (int k = 0; k < 2; ++k)
            if (extIn[k]) span.add(ext[k], ext[k]);
        return span;
    }
};

/// Ray interval of a swept cylinder, clipped to t in [tLo, tHi] (RayCylinder::span()).
Span raySweptCylinder(const Vec3& o, int d, const SweptCylinder& c, double tLo, double tHi)
{
    return RayCylinder(c, d).span(o, tLo, tHi);
}

core::BoundingBox capsuleBox(const Capsule& c)
{
    core::BoundingBox b;
    b.extend(c.c0.cwiseMin(c.c1) - Vec3::Constant(c.r));
    b.extend(c.c0.cwiseMax(c.c1) + Vec3::Constant(c.r));
    return b;
}

core::BoundingBox sweptCylinderBox(const SweptCylinder& c)
{
    // A disc of radius r with normal a spans r sqrt(1 - a_i^2) along axis i.
    Vec3 ext;
    for (int i = 0; i < 3; ++i) ext[i] = c.r * std::sqrt(std::max(0.0, 1.0 - c.axis[i] * c.axis[i]));
    core::BoundingBox b;
    for (const Vec3& p : {c.base, Vec3(c.base + c.height * c.axis)}) {
        for (const Vec3& q : {p, Vec3(p + c.motion)}) {
            b.extend(q - ext);
            b.extend(q + ext);
        }
    }
    return b;
}

void validateSimCutter(const SimCutter& c)
{
    const auto fail = [](const std::string& what) { throw core::UsageError("simulation cutter: " + what); };
    if (!std::isfinite(c.diameter) || c.diameter <= 0) fail("diameter must be > 0 mm");
    if (!std::isfinite(c.fluteLength) || c.fluteLength <= 0) fail("flute length must be > 0 mm");
    const double R = c.diameter / 2;
    if (c.shape == CutterShape::Ball && c.fluteLength < R)
        fail("a ball cutter's flute length must be at least its radius (" + std::to_string(R) + " mm)");
    if (c.shape == CutterShape::Bull) {
        if (!std::isfinite(c.cornerRadius) || c.cornerRadius <= 0 || c.cornerRadius > R)
            fail("a bull cutter's corner radius must lie in (0, diameter/2] mm");
        if (c.fluteLength < c.cornerRadius) fail("a bull cutter's flute length must be at least its corner radius");
    }
}

/// Where a step's work coordinates sit in the stock frame: the A axis (side setups,
/// p_s = Rx(-A) p_w) or a fixed rigid frame (end setups, p_s = toStock (p_w - offset)).
struct StepFrame {
    const Eigen::Matrix3d* toStock = nullptr;  ///< null: the A axis
    Vec3 offset = Vec3::Zero();
};

/// One chordwise step of a move: the work-coordinate tip and the angle (radians) at both
/// ends. A tool point given in the tool's own work-frame offset is exact at both ends.
struct Step {
    Vec3 w0, w1;
    double a0, a1;
    StepFrame frame;
    double dTheta() const { return frame.toStock ? 0.0 : std::abs(a1 - a0); }
    Vec3 map(const Vec3& w, double a) const
    {
        return frame.toStock ? Vec3(*frame.toStock * (w - frame.offset)) : rotateX(w, -a);
    }
    Vec3 at0(const Vec3& offset) const { return map(w0 + offset, a0); }
    Vec3 at1(const Vec3& offset) const { return map(w1 + offset, a1); }
    Vec3 axisMid() const
    {
        return frame.toStock ? Vec3(frame.toStock->col(2)) : rotateX(Vec3::UnitZ(), -0.5 * (a0 + a1));
    }
};

/// Splits the move so that the chord of any tool point (at most `reach` mm from the tip,
/// so at most |tip_yz| + reach from the A axis) stays within tolerance/2 of its helix:
/// sagitta rho dtheta^2 / 8 <= tolerance / 2. A flat disc of radius `lever` (mm, >= 0)
/// across the tool axis at the tip (flat end, bull bottom) is swept with the mid-step
/// axis, so at a step's ends its rim is off by lever sin(dtheta / 2) along the axis: the
/// steps also keep lever dtheta / 2 <= tolerance / 4. Long linear steps are split too (at
/// `maxStep` mm, > 0, infinity for none) so that bounding boxes stay tight.
std::vector<Step> splitMove(const gcode::Vec4& from, const gcode::Vec4& to, double reach, double tolerance,
                            double maxStep, const StepFrame& frame = {}, double lever = 0.0)
{
    const double dA = frame.toStock ? 0.0 : (to.a - from.a) * kPi / 180.0;
    const double rho = std::max(std::hypot(from.y, from.z), std::hypot(to.y, to.z)) + reach;
    double dTheta = std::sqrt(4 * tolerance / rho);
    if (lever > 0) dTheta = std::min(dTheta, tolerance / (2 * lever));
    const double len = std::sqrt((to.x - from.x) * (to.x - from.x) + (to.y - from.y) * (to.y - from.y) +
                                 (to.z - from.z) * (to.z - from.z));
    const double nA = std::ceil(std::abs(dA) / dTheta), nL = std::ceil(len / maxStep);
    const double nD = std::max({1.0, nA, nL});
    if (nD > 1e8) throw core::UsageError("simulation: a move needs more than 1e8 steps at this chord tolerance");
    const auto n = static_cast<std::size_t>(nD);
    auto work = [&](double s) {
        return Vec3(from.x + s * (to.x - from.x), from.y + s * (to.y - from.y), from.z + s * (to.z - from.z));
    };
    auto angle = [&](double s) { return (from.a + s * (to.a - from.a)) * kPi / 180.0; };
    std::vector<Step> steps(n);
    for (std::size_t k = 0; k < n; ++k) {
        const double s0 = static_cast<double>(k) / static_cast<double>(n);
        const double s1 = static_cast<double>(k + 1) / static_cast<double>(n);
        steps[k] = {work(s0), work(s1), angle(s0), angle(s1), frame};
    }
    return steps;
}

struct Primitive {
    bool capsule = true;
    Capsule cap;
    SweptCylinder cyl;
};

/// What a primitive covers in the plane of one grid (the two axes across its rays): a
/// convex polygon of at most 4 vertices (the capsule's segment, or the parallelogram the
/// cylinder's axis sweeps) grown by a disc of radius r. Each row of rays only visits the
/// columns inside it, instead of the whole bounding box (diagonal moves, round tools).
struct Footprint {
    std::array<std::array<double, 2>, 4> v{};
    int n = 0;
    double r = 0;
    /// Per edge (from finish()): its start vertex, x extent and offset normal (times r).
    struct Edge {
        int a = 0;
        bool skip = true;
        double ex = 0, nx = 0, ny = 0;
    };
    std::array<Edge, 4> edge{};
    int edges = 0;

    /// Precomputes the edges (once per primitive and grid instead of once per row).
    void finish()
    {
        edges = n == 2 ? 1 : n;
        for (int i = 0; i < edges; ++i) {
            const auto& A = v[i];
            const auto& B = v[(i + 1) % n];
            const double ex = B[0] - A[0], ey = B[1] - A[1], len = std::hypot(ex, ey);
            Edge& ed = edge[i];
            ed.a = i;
            ed.ex = ex;
            ed.skip = len < 1e-12;
            if (ed.skip) continue;
            ed.nx = -ey / len * r;
            ed.ny = ex / len * r;
        }
    }

    /// Range [lo, hi] of the first plane coordinate on the row where the second one is y;
    /// empty (lo > hi) when the row misses it. Exact for the grown polygon: its boundary
    /// lies on the vertex circles and the edges offset by +-r, and both lie inside it.
    std::pair<double, double> row(double y) const
    {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        const double r2 = r * r;
        for (int i = 0; i < n; ++i) {
            const double dy = y - v[i][1];
            if (dy * dy <= r2) {
                const double w = std::sqrt(r2 - dy * dy);
                lo = std::min(lo, v[i][0] - w);
                hi = std::max(hi, v[i][0] + w);
            }
        }
        for (int i = 0; i < edges; ++i) {
            const Edge& ed = edge[i];
            if (ed.skip) continue;
            const auto& A = v[ed.a];
            const auto& B = v[(ed.a + 1) % n];
            const double ex = ed.ex, nx = ed.nx, ny = ed.ny;
            for (double sgn : {1.0, -1.0}) {
                const double ay = A[1] + sgn * ny, by = B[1] + sgn * ny;
                if ((ay - y) * (by - y) > 0 || ay == by) continue;
                const double t = (y - ay) / (by - ay);
                const double x = A[0] + sgn * nx + t * ex;
                lo = std::min(lo, x);
                hi = std::max(hi, x);
            }
        }
        return {lo, hi};
    }
};

Footprint footprintOf(const Primitive& p, int a1, int a2)
{
    Footprint fp;
    auto put = [&](const Vec3& q) { fp.v[fp.n++] = {q[a1], q[a2]}; };
    if (p.capsule) {
        put(p.cap.c0);
        put(p.cap.c1);
        fp.r = p.cap.r;
    } else {
        const SweptCylinder& c = p.cyl;
        const Vec3 top = c.base + c.height * c.axis;
        put(c.base);
        put(c.base + c.motion);
        put(top + c.motion);
        put(top);
        fp.r = c.r;
    }
    fp.finish();
    return fp;
}

/// Tool cylinder of radius r over heights [z0, z1] above the tip, swept over one step.
/// Within a step it translates with the mid-step axis; cut into slices short enough that
/// a slice (anchored exactly at its mid height at both ends) tilts by at most
/// tiltTolerance at its ends: (height/2) (dtheta/2) <= tiltTolerance. Slices are also at most
/// 2.5 diameters tall: their bounding boxes and spheres then stay close to the sweep (a
/// 12 mm flute of a 3 mm cutter would otherwise visit every ray of a 12 mm box per step),
/// and the slices beyond the material's radius are skipped whole.
void sweptCylinders(const Step& st, double z0, double z1, double r, double tiltTolerance, std::vector<Primitive>& out)
{
    if (z1 <= z0 || r <= 0) return;
    const double dTheta = st.dTheta();
    const double byTilt = dTheta > 0 ? std::ceil((z1 - z0) * dTheta / (4 * tiltTolerance)) : 1.0;
    const double byHeight = std::ceil((z1 - z0) / (5.0 * r));
    const int slices = std::max(1, static_cast<int>(std::max(byTilt, byHeight)));
    const Vec3 a = st.axisMid();
    const double hs = (z1 - z0) / slices;
    for (int i = 0; i < slices; ++i) {
        const double zm = z0 + (i + 0.5) * hs;
        const Vec3 m0 = st.at0(Vec3(0, 0, zm)), m1 = st.at1(Vec3(0, 0, zm));
        Primitive p;
        p.capsule = false;
        p.cyl = {m0 - 0.5 * hs * a, a, m1 - m0, r, hs};
        out.push_back(p);
    }
}

/// The flute volume of `cutter` swept over one step, as convex primitives. Spheres (ball
/// end, bull corner) are exact at both ends whatever the tilt.
void flutePrimitives(const SimCutter& cutter, const Step& st, double tolerance, double scallop,
                     std::vector<Primitive>& out)
{
    const double R = cutter.diameter / 2, L = cutter.fluteLength;
    auto ball = [&](const Vec3& offset, double r) {
        Primitive p;
        p.cap = {st.at0(offset), st.at1(offset), r};
        out.push_back(p);
    };
    // Tilt budgets (see splitMove): a ball's cylinder meets the sphere where both are
    // vertical, so tilting it about its mid height moves its rim by a second-order amount
    // off the sphere: its slices may tilt by tolerance/2 (with the sagitta: <= tolerance).
    // A flat bottom's rim already takes tolerance/4 (splitMove's lever), its slices the
    // other quarter.
    switch (cutter.shape) {
    case CutterShape::Flat: sweptCylinders(st, 0.0, L, R, tolerance / 4, out); break;
    case CutterShape::Ball:
        ball(Vec3(0, 0, R), R);
        sweptCylinders(st, R, L, R, tolerance / 2, out);
        break;
    case CutterShape::Bull: {
        const double rc = std::min(cutter.cornerRadius, R), a0 = R - rc;
        sweptCylinders(st, 0.0, rc, a0, tolerance / 4, out);
        sweptCylinders(st, rc, L, R, tolerance / 2, out);
        if (a0 <= 1e-12) {
            ball(Vec3(0, 0, rc), rc);
            break;
        }
        // Spheres of radius rc on the corner circle; between two of them, spaced by the
        // chord 2 a0 sin(pi / N), the torus is missed by at most rc - sqrt(rc^2 - chord^2/4).
        const double halfChord = std::sqrt(std::max(0.0, scallop * (2 * rc - scallop)));
        const double ratio = std::min(1.0, halfChord / a0);
        const int count = std::max(8, static_cast<int>(std::ceil(kPi / std::asin(ratio))));
        for (int i = 0; i < count; ++i) {
            const double phi = 2 * kPi * i / count;
            ball(Vec3(a0 * std::cos(phi), a0 * std::sin(phi), rc), rc);
        }
        break;
    }
    }
}

/// A cheap superset of raySweptCylinder()'s interval on the rays of one grid d, for
/// skipping rays whose material it misses. With e = o - base, u = e_d, perp() the part
/// across the axis a: a point o + t u lies in the sweep when, for some s in [0, 1],
///  - axially 0 <= e.a + t u_d - s (motion.a) <= height, so t lies between
///    (min(0, motion.a) - e.a) / u_d and (height + max(0, motion.a) - e.a) / u_d;
///  - radially |perp(e) + t F - s G| <= r with F = perp(u), G = perp(motion), whose
///    projection on F gives |e.F + t |F|^2 - s G.F| <= r |F|.
/// Both bounds are widened by a margin far above the rounding of the exact computation
/// (whose points satisfy the constraints only to rounding), so that the computed exact
/// interval always lies inside.
struct CylinderBound {
    Vec3 base = Vec3::Zero(), axis = Vec3::UnitZ(), F = Vec3::Zero();
    int d = 0;
    bool axial = false, radial = false;
    double ua = 0, aLo = 0, aHi = 0, ff = 0, rLo = 0, rHi = 0, margin = 0, invUa = 0, invFf = 0;

    CylinderBound() = default;
    CylinderBound(const SweptCylinder& c, int grid) : base(c.base), axis(c.axis), d(grid)
    {
        ua = c.axis[d];
        const double da = c.motion.dot(c.axis);
        Vec3 u = Vec3::Zero();
        u[d] = 1.0;
        F = u - ua * c.axis;
        ff = F.squaredNorm();
        const double scale = c.r + c.height + c.motion.norm() + 1.0;
        axial = std::abs(ua) > 1e-6;
        aLo = std::min(0.0, da);
        aHi = c.height + std::max(0.0, da);
        if (axial) invUa = 1.0 / ua;
        radial = ff > 1e-6;
        if (radial) {
            invFf = 1.0 / ff;
            const double gf = (c.motion - da * c.axis).dot(F), rf = c.r * std::sqrt(ff);
            rLo = std::min(0.0, gf) - rf;
            rHi = std::max(0.0, gf) + rf;
        }
        margin = 1e-6 * scale;
    }

    /// [lo, hi] containing the exact interval along the ray through o for t in [tLo, tHi]
    /// (infinite when unbounded; lo > hi when the ray misses). The products by the
    /// reciprocals differ from the quotients by a few ulps, far inside the margin.
    std::pair<double, double> range(const Vec3& o, double tLo, double tHi) const
    {
        double lo = -std::numeric_limits<double>::infinity(), hi = -lo;
        const Vec3 e = o - base;
        const double ea = e.dot(axis);
        if (axial) {
            double t0 = (aLo - ea) * invUa, t1 = (aHi - ea) * invUa;
            if (t0 > t1) std::swap(t0, t1);
            const double m = margin * (1.0 + std::abs(ea)) * std::abs(invUa);
            lo = t0 - m;
            hi = t1 + m;
        } else {
            // Ray (almost) across the axis: its axial coordinate ea + t u_d barely varies
            // over [tLo, tHi]; rays whose whole range misses the axial slab miss the sweep
            // (the rays beside a slice's ends, which the footprint's round caps include).
            const double u0 = ua * tLo, u1 = ua * tHi;
            const double m = margin * (1.0 + std::abs(ea) + std::abs(u0) + std::abs(u1));
            if (ea + std::max(u0, u1) < aLo - m || ea + std::min(u0, u1) > aHi + m) return {1.0, 0.0};
        }
        if (radial) {
            const double ef = e.dot(F);
            const double m = margin * (1.0 + std::abs(ef)) * invFf;
            lo = std::max(lo, (rLo - ef) * invFf - m);
            hi = std::min(hi, (rHi - ef) * invFf + m);
        }
        return {lo, hi};
    }
};

/// A swept cylinder's exact ray interval (RayCylinder) and its cheap superset
/// (CylinderBound) for one grid, set up on the first ray whose material reaches the
/// primitive's box (most primitives of small finishing moves meet no material at all).
struct LazyCylinderRays {
    const SweptCylinder& cyl;
    int grid;
    bool ready = false;
    CylinderBound bound;
    RayCylinder exact;

    LazyCylinderRays(const SweptCylinder& c, int g) : cyl(c), grid(g) {}
    void prepare()
    {
        if (ready) return;
        bound = CylinderBound(cyl, grid);
        exact = RayCylinder(cyl, grid);
        ready = true;
    }
    /// Whether the exact interval, whatever it is, cannot change `list`: its axial slab
    /// (exact, see RayCylinder::axialSlab) holds no material that subtract() would take.
    bool noOp(const IntervalList& list, const Vec3& o, double tLo, double tHi, double minPiece)
    {
        prepare();
        double t0, t1;
        if (exact.kind == RayCylinder::Kind::General) return false;
        if (!exact.axialSlab(o, tLo, tHi, t0, t1)) return true;
        return subtractIsNoOp(list, t0, t1, minPiece);
    }
    /// Whether `list` meets the cheap superset of the exact interval on [tLo, tHi]: when
    /// not, the exact interval cannot change the ray nor overlap its material.
    bool mayMeet(const IntervalList& list, const Vec3& o, double tLo, double tHi)
    {
        prepare();
        const auto [lo, hi] = bound.range(o, tLo, tHi);
        return lo <= hi && meets(list, std::max(lo, tLo), std::min(hi, tHi));
    }
};

} // namespace

// ---------------------------------------------------------------------------------------
// DexelStock

/// Internal helpers with access to the grids.
struct DexelAccess {
    static int p1(int d) { return (d + 1) % 3; }
    static int p2(int d) { return (d + 2) % 3; }

    /// Index range [lo, hi] of the rays of grid d's perpendicular axis `ax` whose
    /// coordinates lie in [a, b]; empty when lo > hi.
    static std::pair<int, int> range(const DexelStock& s, int ax, double a, double b)
    {
        const double fa = std::ceil((a - s.origin_[ax]) / s.h_ - 0.5);
        const double fb = std::floor((b - s.origin_[ax]) / s.h_ - 0.5);
        const double lo = std::max(0.0, fa), hi = std::min(static_cast<double>(s.n_[ax] - 1), fb);
        return {static_cast<int>(lo), static_cast<int>(hi)};
    }

    static double coord(const DexelStock& s, int ax, int i) { return s.origin_[ax] + (i + 0.5) * s.h_; }

    /// Bits of the 64 segments along grid d that [t0, t1] meets.
    static std::uint64_t segmentBits(const DexelStock& s, int d, double t0, double t1)
    {
        const double seg = s.n_[d] * s.h_ / 64.0;
        const double k0 = std::floor((t0 - s.origin_[d]) / seg), k1 = std::floor((t1 - s.origin_[d]) / seg);
        if (k1 < 0 || k0 > 63 || k1 < k0) return 0;
        const int a = static_cast<int>(std::max(0.0, k0)), b = static_cast<int>(std::min(63.0, k1));
        return (~std::uint64_t{0} >> (63 - b)) & (~std::uint64_t{0} << a);
    }

    /// Recomputes the bits of brick (b1, b2) of grid d from its rays.
    static void refreshBrick(DexelStock& s, int d, int b1, int b2)
    {
        const int a1 = p1(d), a2 = p2(d);
        // The bits only steer which bricks are skipped: any superset of the material's
        // segments gives the same cuts. A multiplication by the inverse segment length
        // (instead of segmentBits' division) is off by far less than the 1e-9 segment by
        // which each end is widened here, so the result still contains segmentBits'.
        const double inv = 64.0 / (s.n_[d] * s.h_), o = s.origin_[d];
        std::uint64_t bits = 0;
        for (int i2 = b2 * kBrick; i2 < std::min(s.n_[a2], (b2 + 1) * kBrick); ++i2)
            for (int i1 = b1 * kBrick; i1 < std::min(s.n_[a1], (b1 + 1) * kBrick); ++i1) {
                const std::size_t ray = static_cast<std::size_t>(i1) + static_cast<std::size_t>(s.n_[a1]) * i2;
                if (s.rayStale_[d][ray]) {
                    std::uint64_t rb = 0;
                    for (const Interval& iv : s.rays_[d][ray]) {
                        const double k0 = std::floor((iv.lo - o) * inv - 1e-9), k1 = std::floor((iv.hi - o) * inv + 1e-9);
                        if (k1 < 0 || k0 > 63) continue;
                        const int ka = k0 < 0 ? 0 : static_cast<int>(k0), kb = k1 > 63 ? 63 : static_cast<int>(k1);
                        rb |= (~std::uint64_t{0} >> (63 - kb)) & (~std::uint64_t{0} << ka);
                    }
                    s.rayBits_[d][ray] = rb;
                    s.rayStale_[d][ray] = 0;
                }
                bits |= s.rayBits_[d][ray];
            }
        const std::size_t b = static_cast<std::size_t>(b1) + static_cast<std::size_t>(s.bricksAcross_[d]) * b2;
        s.brickBits_[d][b] = bits;
        s.brickDirty_[d][b] = 0;
    }

    /// Rows [i2lo, i2hi] of grid d that forRaysInBox visits for `box` (stride 1); empty
    /// (lo > hi) when it visits none.
    static std::pair<int, int> boxRows(const DexelStock& s, const core::BoundingBox& box, int d)
    {
        const int a1 = p1(d), a2 = p2(d);
        const auto [i1lo, i1hi] = range(s, a1, box.min[a1], box.max[a1]);
        const auto rows = range(s, a2, box.min[a2], box.max[a2]);
        if (i1lo > i1hi || rows.first > rows.second) return {1, 0};
        return rows;
    }

    /// Calls f(d, rayIndex, origin, tLo, tHi) -> double for every ray of every grid in the
    /// box; rows in parallel when there are many and `parallel`; returns the sum in row order.
    /// `mutableStock`: the same stock when f may remove material (cut): bricks are then
    /// refreshed when dirty and marked dirty where f returned > 0. Null: read-only (bits
    /// possibly stale, still a superset).
    /// `rowClass` (0 .. classes - 1; -1 all rows): only the rows of the brick rows b2 with
    /// b2 % classes == rowClass (and, with a stride, rows that are multiples of it), so that
    /// calls on different classes share no brick and may run concurrently (each serial). `rowSums` (with onlyGrid and stride 1): each row's
    /// sum is stored at rowSums[i2 - boxRows().first] (the caller adds them in row order,
    /// which is how the sum is formed here).
    template <class F>
    static double forRaysInBox(const DexelStock& s, const core::BoundingBox& box, F&& f, bool parallel = true,
                               int stride = 1, const Primitive* prim = nullptr, DexelStock* mutableStock = nullptr,
                               int onlyGrid = -1, int rowClass = -1, double* rowSums = nullptr, int classes = 2)
    {
        double total = 0.0;
        for (int d = 0; d < 3; ++d) {
            if (onlyGrid >= 0 && d != onlyGrid) continue;
            const int a1 = p1(d), a2 = p2(d);
            auto [i1lo, i1hi] = range(s, a1, box.min[a1], box.max[a1]);
            auto [i2lo, i2hi] = range(s, a2, box.min[a2], box.max[a2]);
            if (stride > 1) {  // only rays whose indices are multiples of the stride
                i1lo = (i1lo + stride - 1) / stride * stride;
                i2lo = (i2lo + stride - 1) / stride * stride;
            }
            if (i1lo > i1hi || i2lo > i2hi) continue;
            const double tLo = std::max(box.min[d], s.origin_[d]);
            const double tHi = std::min(box.max[d], s.origin_[d] + s.n_[d] * s.h_);
            if (tLo > tHi) continue;
            if (rowClass >= 0) {  // no brick row of this class in the box: nothing to visit
                const int b2first = i2lo / kBrick;
                if (b2first + ((rowClass - b2first % classes) % classes + classes) % classes > i2hi / kBrick) continue;
            }
            const std::uint64_t want = segmentBits(s, d, tLo, tHi);
            if (want == 0) continue;
            Footprint fp;
            if (prim) fp = footprintOf(*prim, a1, a2);
            const int rows = i2hi - i2lo + 1;
            const std::size_t count = static_cast<std::size_t>(rows) * (i1hi - i1lo + 1);
            const bool serial = !parallel || count < 4096 || rows < 2 || stride > 1;
            // Parallel rows go by whole brick rows: each brick is refreshed and marked by one task.
            DexelStock* refresh = mutableStock;
            // A brick a row cut into is marked dirty only once its whole brick row is
            // done (flushDirty): marking at once would make each of the brick's next rows
            // in this pass refresh its 64 rays again (up to 8 refreshes per primitive).
            auto row = [&, d = d, a1 = a1, a2 = a2, i1lo = i1lo, i1hi = i1hi](int i2, std::vector<std::size_t>& cutBricks) {
                double sum = 0.0;
                Vec3 o = Vec3::Zero();
                o[a2] = coord(s, a2, i2);
                int c0 = i1lo, c1 = i1hi;
                if (prim) {
                    const auto [lo, hi] = fp.row(o[a2]);
                    if (!(lo <= hi)) return 0.0;
                    const auto [r0, r1] = range(s, a1, lo, hi);
                    c0 = std::max(c0, r0);
                    c1 = std::min(c1, r1);
                    if (stride > 1) c0 = (c0 + stride - 1) / stride * stride;
                }
                const int b2 = i2 / kBrick;
                const std::size_t brickRow = static_cast<std::size_t>(s.bricksAcross_[d]) * b2;
                for (int i1 = c0; i1 <= c1;) {
                    // One brick's columns at a time: skipped whole when its bits miss.
                    const int b1 = i1 / kBrick, end = std::min(c1, b1 * kBrick + kBrick - 1);
                    const std::size_t b = brickRow + static_cast<std::size_t>(b1);
                    if ((s.brickBits_[d][b] & want) != 0 && refresh && s.brickDirty_[d][b])
                        refreshBrick(*refresh, d, b1, b2);
                    if ((s.brickBits_[d][b] & want) == 0) {
                        i1 = end + 1;
                        if (stride > 1) i1 = (i1 + stride - 1) / stride * stride;
                        continue;
                    }
                    double brickSum = 0.0;
                    for (; i1 <= end; i1 += stride) {
                        o[a1] = coord(s, a1, i1);
                        brickSum +=
                            f(d, static_cast<std::size_t>(i1) + static_cast<std::size_t>(s.n_[a1]) * i2, o, tLo, tHi);
                    }
                    if (refresh && brickSum > 0) cutBricks.push_back(b);
                    sum += brickSum;
                }
                return sum;
            };
            auto flushDirty = [&, d = d](std::vector<std::size_t>& cutBricks) {
                for (const std::size_t b : cutBricks) refresh->brickDirty_[d][b] = 1;
                cutBricks.clear();
            };
            if (rowClass >= 0) {
                thread_local std::vector<std::size_t> cutStore;
                auto& cutBricks = cutStore;
                cutBricks.clear();
                const int b2first = i2lo / kBrick;
                for (int b2 = b2first + ((rowClass - b2first % classes) % classes + classes) % classes;
                     b2 <= i2hi / kBrick; b2 += classes) {
                    int r0 = std::max(i2lo, b2 * kBrick);
                    if (stride > 1) r0 = (r0 + stride - 1) / stride * stride;
                    for (int i2 = r0; i2 <= std::min(i2hi, b2 * kBrick + kBrick - 1); i2 += stride) {
                        const double v = row(i2, cutBricks);
                        if (rowSums) rowSums[i2 - i2lo] = v;
                        total += v;
                    }
                    flushDirty(cutBricks);
                }
            } else if (serial) {
                thread_local std::vector<std::size_t> cutStore;
                auto& cutBricks = cutStore;
                cutBricks.clear();
                for (int i2 = i2lo; i2 <= i2hi; i2 += stride) {
                    const double v = row(i2, cutBricks);
                    if (rowSums) rowSums[i2 - i2lo] = v;
                    total += v;
                    if (i2 + stride > i2hi || (i2 + stride) / kBrick != i2 / kBrick) flushDirty(cutBricks);
                }
            } else {
                std::vector<double> sums(rows, 0.0);
                tbb::parallel_for(tbb::blocked_range<int>(i2lo / kBrick, i2hi / kBrick + 1),
                                  [&](const tbb::blocked_range<int>& r) {
                                      std::vector<std::size_t> cutBricks;
                                      for (int b2 = r.begin(); b2 != r.end(); ++b2) {
                                          for (int i2 = std::max(i2lo, b2 * kBrick);
                                               i2 <= std::min(i2hi, b2 * kBrick + kBrick - 1); ++i2)
                                              sums[i2 - i2lo] = row(i2, cutBricks);
                                          flushDirty(cutBricks);
                                      }
                                  });
                for (double v : sums) total += v;
                if (rowSums) std::copy(sums.begin(), sums.end(), rowSums);
            }
        }
        return total;
    }

    static Span interval(int d, const Vec3& o, const Primitive& p, double tLo, double tHi)
    {
        if (p.capsule) {
            Span sp = rayCapsule(o, d, p.cap);
            sp.lo = std::max(sp.lo, tLo);
            sp.hi = std::min(sp.hi, tHi);
            return sp;
        }
        return raySweptCylinder(o, d, p.cyl, tLo, tHi);
    }

    /// Whether primitive p stays outside the material's radius about the X axis (stock
    /// frame): its centre segment's distance from the axis minus its bounding radius.
    static bool beyondMaterialRadius(const DexelStock& s, const Primitive& p)
    {
        Vec3 c0, c1;
        double rb;
        if (p.capsule) {
            c0 = p.cap.c0;
            c1 = p.cap.c1;
            rb = p.cap.r;
        } else {
            c0 = p.cyl.base + 0.5 * p.cyl.height * p.cyl.axis;
            c1 = c0 + p.cyl.motion;
            rb = std::sqrt(r2_bound(p.cyl.r, p.cyl.height));
        }
        // Distance from the origin of the YZ projection of the segment c0 c1.
        const double y0 = c0.y(), z0 = c0.z(), dy = c1.y() - y0, dz = c1.z() - z0;
        const double len2 = dy * dy + dz * dz;
        const double t = len2 > 0 ? std::clamp(-(y0 * dy + z0 * dz) / len2, 0.0, 1.0) : 0.0;
        return std::hypot(y0 + t * dy, z0 + t * dz) - rb >= s.materialRadius_;
    }

    static core::BoundingBox boxOf(const Primitive& p) { return p.capsule ? capsuleBox(p.cap) : sweptCylinderBox(p.cyl); }

    /// Cuts primitive p from grid `grid` only, rows of brick-row class `rowClass` of
    /// `classes` (-1 all), row sums to `rowSums` (see forRaysInBox). The three grids share
    /// no data, and the row classes of a grid share no brick, so simulate() runs the
    /// (grid, class) parts concurrently, each part over the batch in the primitives' order.
    static double cutPrimitive(DexelStock& s, const Primitive& p, int grid, int rowClass = -1, double* rowSums = nullptr,
                               int classes = 2)
    {
        const core::BoundingBox box = boxOf(p);
        const double minPiece = kSliverFraction * s.h_;
        LazyCylinderRays cyl(p.cyl, grid);
        return forRaysInBox(s, box, [&](int d, std::size_t ray, const Vec3& o, double tLo, double tHi) {
            IntervalList& list = s.rays_[d][ray];
            // Rays whose material does not reach into the primitive's box range along
            // them cannot lose anything: skip the exact interval.
            if (!meets(list, tLo, tHi)) return 0.0;
            // Nor those whose material misses a cheap superset of the exact interval
            // (subtract() would leave them untouched: the result is the same).
            if (!p.capsule && (cyl.noOp(list, o, tLo, tHi, minPiece) || !cyl.mayMeet(list, o, tLo, tHi))) return 0.0;
            const Span sp = p.capsule ? interval(d, o, p, tLo, tHi) : cyl.exact.span(o, tLo, tHi);
            if (sp.empty()) return 0.0;
            const double removed = subtract(list, sp.lo, sp.hi, minPiece);
            if (removed > 0) s.rayStale_[d][ray] = 1;
            return removed;
        }, /*parallel=*/rowClass < 0, /*stride=*/1, &p, &s, grid, rowClass, rowSums, classes);
    }

    /// Highest work-frame Z of the grid box in a fixed frame, mm.
    static double workTop(const DexelStock& s, const StepFrame& frame)
    {
        const Vec3 up = frame.toStock->col(2);  // work +Z in the stock frame
        double top = -std::numeric_limits<double>::infinity();
        for (int c = 0; c < 8; ++c) {
            const Vec3 p = s.origin_ + s.h_ * Vec3((c & 1) ? s.n_[0] : 0, (c & 2) ? s.n_[1] : 0, (c & 4) ? s.n_[2] : 0);
            top = std::max(top, up.dot(p) + frame.offset.z());
        }
        return top;
    }

    /// A contact check, prepared (collisionImpl): its shank primitives [primBegin, primEnd)
    /// in a batch's list and its ray stride; inactive when an early-out says it meets nothing.
    struct PreparedContact {
        std::size_t primBegin = 0, primEnd = 0;
        int stride = 1;
        bool active = false;
    };

    /// Validates a cut and appends its flute primitives (those that may reach the
    /// material) to `prims`; nothing when an early-out shows it cuts nothing.
    static void prepareCut(const DexelStock& s, const SimCutter& cutter, const gcode::Vec4& from,
                           const gcode::Vec4& to, double chordTolerance, const StepFrame& frame,
                           std::vector<Primitive>& prims);
    /// Validates a contact check and appends its shank primitives to `prims`.
    static PreparedContact prepareContact(const DexelStock& s, const SimCutter& cutter, double shankLength,
                                          const gcode::Vec4& from, const gcode::Vec4& to, const StepFrame& frame,
                                          double sampleSpacing, std::vector<Primitive>& prims);
    /// The rays of grid d, brick-row class rowClass of `classes`, that the contact's
    /// primitives meet: appends (ray, length of the union of the sweep's intervals inside
    /// the material) to `out`, in ray order. `hits` is scratch.
    static void contactPart(const DexelStock& s, const Primitive* prims, std::size_t count, int stride, int d,
                            int rowClass, int classes, std::vector<std::pair<std::size_t, Span>>& hits,
                            std::vector<std::pair<std::size_t, double>>& out);
    static std::vector<DexelStock::SimOutcome> simulateImpl(DexelStock& s, const std::vector<DexelStock::SimMove>& moves);
    static double collisionImpl(const DexelStock& s, const SimCutter& cutter, double shankLength,
                                const gcode::Vec4& from, const gcode::Vec4& to, const StepFrame& frame,
                                double sampleSpacing);

    static double nodeCoord(const DexelStock& s, int ax, long i, int m) { return s.origin_[ax] + (m * i + 0.5) * s.h_; }
};

void DexelStock::init(const core::BoundingBox& box, double resolution)
{
    if (!std::isfinite(resolution) || resolution <= 0)
        throw core::UsageError("dexel stock: resolution must be > 0 mm, got " + std::to_string(resolution));
    h_ = resolution;
    origin_ = box.min - Vec3::Constant(resolution);
    double total = 0;
    for (int a = 0; a < 3; ++a) {
        const double cells = std::ceil((box.max[a] - box.min[a]) / resolution) + 2;
        if (cells > 2e6) throw core::UsageError("dexel stock: resolution too fine for the stock size");
        n_[a] = static_cast<int>(cells);
    }
    for (int d = 0; d < 3; ++d) {
        const double count = static_cast<double>(n_[DexelAccess::p1(d)]) * n_[DexelAccess::p2(d)];
        if (count > 2147483647.0) throw core::UsageError("dexel stock: more than 2^31 rays in one grid");
        total += count;
    }
    (void)total;
    for (int d = 0; d < 3; ++d) {
        rays_[d].assign(static_cast<std::size_t>(n_[DexelAccess::p1(d)]) * n_[DexelAccess::p2(d)], IntervalList{});
        const int b1 = (n_[DexelAccess::p1(d)] + kBrick - 1) / kBrick, b2 = (n_[DexelAccess::p2(d)] + kBrick - 1) / kBrick;
        bricksAcross_[d] = b1;
        // Everything may hold material and is dirty: the first visit computes the bits.
        brickBits_[d].assign(static_cast<std::size_t>(b1) * b2, ~std::uint64_t{0});
        brickDirty_[d].assign(static_cast<std::size_t>(b1) * b2, 1);
        rayBits_[d].assign(rays_[d].size(), ~std::uint64_t{0});
        rayStale_[d].assign(rays_[d].size(), 1);
    }
}

DexelStock DexelStock::cylinder(double diameter, double length, double resolution)
{
    if (!std::isfinite(diameter) || diameter <= 0 || !std::isfinite(length) || length <= 0)
        throw core::UsageError("dexel stock: cylinder diameter and length must be > 0 mm");
    if (!(resolution > 0) || resolution > std::min(diameter, length))
        throw core::UsageError("dexel stock: resolution must lie in (0, min(diameter, length)] mm, got " +
                               std::to_string(resolution));
    const double R = diameter / 2;
    core::BoundingBox box;
    box.extend(Vec3(0, -R, -R));
    box.extend(Vec3(length, R, R));
    DexelStock s;
    s.init(box, resolution);
    s.materialRadius_ = R;
    for (int d = 0; d < 3; ++d) {
        const int a1 = DexelAccess::p1(d), a2 = DexelAccess::p2(d);
        for (int i2 = 0; i2 < s.n_[a2]; ++i2)
            for (int i1 = 0; i1 < s.n_[a1]; ++i1) {
                Vec3 o = Vec3::Zero();
                o[a1] = DexelAccess::coord(s, a1, i1);
                o[a2] = DexelAccess::coord(s, a2, i2);
                Interval iv{};
                if (d == 0) {
                    if (o.y() * o.y() + o.z() * o.z() >= R * R) continue;
                    iv = {0.0f, static_cast<float>(length)};
                } else {
                    if (o.x() < 0 || o.x() > length) continue;
                    const double other = d == 1 ? o.z() : o.y();
                    if (std::abs(other) >= R) continue;
                    const double half = std::sqrt(R * R - other * other);
                    iv = {static_cast<float>(-half), static_cast<float>(half)};
                }
                s.rays_[d][static_cast<std::size_t>(i1) + static_cast<std::size_t>(s.n_[a1]) * i2].assign(&iv, 1);
            }
    }
    return s;
}

DexelStock DexelStock::fromMesh(const core::Mesh& closedMesh, double resolution)
{
    closedMesh.validate("stock mesh");
    if (closedMesh.empty()) throw core::InputError("stock mesh: no faces");
    core::CheckParams cp;
    cp.selfIntersections = false;
    cp.maxExamples = 1;
    const core::CheckReport rep = core::checkMesh(closedMesh, cp);
    if (!rep.closed())
        throw core::InputError("stock mesh: not closed (" + std::to_string(rep.boundaryEdgeCount) + " boundary, " +
                               std::to_string(rep.nonManifoldEdgeCount) + " non-manifold edges)");
    const core::BoundingBox box = closedMesh.bounds();
    if (!(resolution > 0) || resolution > box.size().maxCoeff())
        throw core::UsageError("dexel stock: resolution must lie in (0, mesh size] mm, got " + std::to_string(resolution));
    DexelStock s;
    s.init(box, resolution);
    // The distance to the X axis is convex: its maximum over a triangle is at a vertex.
    s.materialRadius_ = 0.0;
    for (const Vec3& v : closedMesh.vertices) s.materialRadius_ = std::max(s.materialRadius_, std::hypot(v.y(), v.z()));
    const auto tris = closedMesh.triangles();
    const auto& V = closedMesh.vertices;

    for (int d = 0; d < 3; ++d) {
        const int a1 = DexelAccess::p1(d), a2 = DexelAccess::p2(d);
        std::vector<std::pair<std::size_t, float>> hits;
        for (const auto& tri : tris) {
            std::array<core::Index, 3> idx = tri;
            auto P = [&](core::Index i) { return std::array<double, 2>{V[i][a1], V[i][a2]}; };
            // Edge function of the directed edge (i -> j) at q, computed with the endpoints
            // in index order so that both faces sharing an edge get the very same number.
            auto edgeFn = [&](core::Index i, core::Index j, double q1, double q2) {
                const bool swap = i > j;
                const auto A = P(swap ? j : i), B = P(swap ? i : j);
                const double v = (B[0] - A[0]) * (q2 - A[1]) - (B[1] - A[1]) * (q1 - A[0]);
                return swap ? -v : v;
            };
            const auto A = P(idx[0]), B = P(idx[1]), C = P(idx[2]);
            double area = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
            if (area == 0) continue;
            if (area < 0) {
                std::swap(idx[1], idx[2]);
                area = -area;
            }
            // Top-left rule: on an edge exactly, the point belongs to the face whose edge
            // points "up" (or left when horizontal): exactly one of two opposite edges.
            auto owns = [&](core::Index i, core::Index j) {
                const auto Pi = P(i), Pj = P(j);
                const double dy = Pj[1] - Pi[1], dx = Pj[0] - Pi[0];
                return dy > 0 || (dy == 0 && dx < 0);
            };
            const double lo1 = std::min({A[0], B[0], C[0]}), hi1 = std::max({A[0], B[0], C[0]});
            const double lo2 = std::min({A[1], B[1], C[1]}), hi2 = std::max({A[1], B[1], C[1]});
            const auto [i1lo, i1hi] = DexelAccess::range(s, a1, lo1, hi1);
            const auto [i2lo, i2hi] = DexelAccess::range(s, a2, lo2, hi2);
            const bool own0 = owns(idx[1], idx[2]), own1 = owns(idx[2], idx[0]), own2 = owns(idx[0], idx[1]);
            for (int i2 = i2lo; i2 <= i2hi; ++i2) {
                const double q2 = DexelAccess::coord(s, a2, i2);
                for (int i1 = i1lo; i1 <= i1hi; ++i1) {
                    const double q1 = DexelAccess::coord(s, a1, i1);
                    const double w0 = edgeFn(idx[1], idx[2], q1, q2);
                    const double w1 = edgeFn(idx[2], idx[0], q1, q2);
                    const double w2 = edgeFn(idx[0], idx[1], q1, q2);
                    if (w0 < 0 || w1 < 0 || w2 < 0) continue;
                    if ((w0 == 0 && !own0) || (w1 == 0 && !own1) || (w2 == 0 && !own2)) continue;
                    const double sum = w0 + w1 + w2;
                    const double t = (w0 * V[idx[0]][d] + w1 * V[idx[1]][d] + w2 * V[idx[2]][d]) / sum;
                    hits.emplace_back(static_cast<std::size_t>(i1) + static_cast<std::size_t>(s.n_[a1]) * i2,
                                      static_cast<float>(t));
                }
            }
        }
        std::sort(hits.begin(), hits.end());
        std::vector<Interval> ivs;
        for (std::size_t b = 0; b < hits.size();) {
            std::size_t e = b;
            while (e < hits.size() && hits[e].first == hits[b].first) ++e;
            ivs.clear();
            // Parity: crossings pair up; an odd last one (a grazing hit) is dropped.
            for (std::size_t k = b; k + 1 < e; k += 2) {
                const float lo = hits[k].second, hi = hits[k + 1].second;
                if (hi <= lo) continue;
                if (!ivs.empty() && lo <= ivs.back().hi) ivs.back().hi = std::max(ivs.back().hi, hi);
                else ivs.push_back({lo, hi});
            }
            s.rays_[d][hits[b].first].assign(ivs.data(), static_cast<std::uint32_t>(ivs.size()));
            b = e;
        }
    }
    return s;
}

core::BoundingBox DexelStock::bounds() const
{
    core::BoundingBox b;
    b.extend(origin_);
    b.extend(origin_ + h_ * Vec3(n_[0], n_[1], n_[2]));
    return b;
}

const IntervalList& DexelStock::ray(int axis, int i1, int i2) const
{
    return rays_[axis][static_cast<std::size_t>(i1) + static_cast<std::size_t>(n_[DexelAccess::p1(axis)]) * i2];
}

std::vector<Interval> DexelStock::rayIntervals(int axis, int i1, int i2) const
{
    if (axis < 0 || axis > 2 || i1 < 0 || i2 < 0 || i1 >= n_[DexelAccess::p1(axis)] || i2 >= n_[DexelAccess::p2(axis)])
        throw core::UsageError("dexel stock: ray index out of range");
    const IntervalList& l = ray(axis, i1, i2);
    return {l.begin(), l.end()};
}

namespace {

/// Lower bound (mm) of the distance from the A axis of any point of the work-frame box
/// y in [y0 - r, y1 + r], z in [z0, z1]: rotation about X keeps distances to the axis.
double axisDistanceBound(double y0, double y1, double z0, double z1, double r)
{
    const double lo = std::min(y0, y1) - r, hi = std::max(y0, y1) + r;
    const double dy = lo > 0 ? lo : hi < 0 ? -hi : 0.0;
    const double dz = z0 > 0 ? z0 : z1 < 0 ? -z1 : 0.0;
    return std::hypot(dy, dz);
}

} // namespace

namespace {

StepFrame fixedFrame(const Eigen::Matrix3d& stockToWorkRotation, const Vec3& offset, Eigen::Matrix3d& storage)
{
    const double orthogonality = (stockToWorkRotation * stockToWorkRotation.transpose() - Eigen::Matrix3d::Identity())
                                     .cwiseAbs()
                                     .maxCoeff();
    if (!stockToWorkRotation.allFinite() || !offset.allFinite() || orthogonality > 1e-6 ||
        stockToWorkRotation.determinant() < 0)
        throw core::UsageError("simulation: the setup frame is not a finite rotation and offset");
    storage = stockToWorkRotation.transpose();
    return {&storage, offset};
}

gcode::Vec4 noA(const Vec3& p) { return {p.x(), p.y(), p.z(), 0.0}; }
gcode::Vec4 noA(const gcode::Vec4& p) { return {p.x, p.y, p.z, 0.0}; }

/// Bands of brick rows per grid in simulate(): part (d, c) owns the brick rows b2 with
/// b2 % kClasses == c of grid d. Parts share no ray and no brick, so 3 x kClasses streams
/// run over a batch concurrently; 12 parts keep 2 cores balanced (the grids differ in size
/// and in how much of each move they see).
constexpr int kClasses = 4;

/// Whether the rows [r.first, r.second] include a brick row of class c.
bool rowsMeetClass(const std::pair<int, int>& r, int c)
{
    if (r.first > r.second) return false;
    const int b0 = r.first / kBrick, b1 = r.second / kBrick;
    const int b = b0 + ((c - b0 % kClasses) % kClasses + kClasses) % kClasses;
    return b <= b1;
}

} // namespace

void DexelAccess::prepareCut(const DexelStock& s, const SimCutter& cutter, const gcode::Vec4& from,
                             const gcode::Vec4& to, double chordTolerance, const StepFrame& frame,
                             std::vector<Primitive>& prims)
{
    validateSimCutter(cutter);
    if (!(chordTolerance > 0) || !std::isfinite(chordTolerance))
        throw core::UsageError("simulation: chord tolerance must be > 0 mm");
    if (!finite(from) || !finite(to)) throw core::UsageError("simulation: move end is not finite");
    const double R = cutter.diameter / 2;
    // A-axis moves whose flutes stay outside the material's radius touch nothing (rapids
    // and links above the stock): the common case, answered without visiting a ray.
    if (!frame.toStock &&
        axisDistanceBound(from.y, to.y, std::min(from.z, to.z), std::max(from.z, to.z) + cutter.fluteLength, R) >=
            s.materialRadius_)
        return;
    if (frame.toStock && std::min(from.z, to.z) >= workTop(s, frame)) return;
    const double reach = cutter.fluteLength + R;
    // The flat disc at the tip: the whole end of a flat cutter, the bottom inside a bull's corner.
    const double lever = cutter.shape == CutterShape::Flat   ? R
                         : cutter.shape == CutterShape::Bull ? std::max(0.0, R - cutter.cornerRadius)
                                                             : 0.0;
    // Without A motion a move is one straight sweep, exact per ray in one step: the
    // footprint rows keep its rays to the sweep's own, so long steps waste nothing, while
    // cutting them into pieces would make the rays along the move (and the overlaps of
    // the pieces) compute the same interval once per piece.
    const bool rotates = !frame.toStock && from.a != to.a;
    const double maxStep = rotates ? std::max(2 * cutter.diameter, 8 * s.h_) : std::numeric_limits<double>::infinity();
    const auto steps = splitMove(from, to, reach, chordTolerance, maxStep, frame, lever);
    const double scallop = std::min(chordTolerance, s.h_ / 4);
    const std::size_t first = prims.size();
    for (const Step& st : steps) flutePrimitives(cutter, st, chordTolerance, scallop, prims);
    prims.erase(std::remove_if(prims.begin() + static_cast<std::ptrdiff_t>(first), prims.end(),
                               [&](const Primitive& p) { return beyondMaterialRadius(s, p); }),
                prims.end());
}

DexelAccess::PreparedContact DexelAccess::prepareContact(const DexelStock& s, const SimCutter& cutter,
                                                         double shankLength, const gcode::Vec4& from,
                                                         const gcode::Vec4& to, const StepFrame& frame,
                                                         double sampleSpacing, std::vector<Primitive>& prims)
{
    PreparedContact pc;
    if (!std::isfinite(sampleSpacing) || sampleSpacing < 0)
        throw core::UsageError("simulation: collision sample spacing must be >= 0 mm");
    pc.stride = std::max(1, static_cast<int>(std::floor(sampleSpacing / s.h_ + 1e-9)));
    validateSimCutter(cutter);
    if (!std::isfinite(cutter.shankDiameter) || cutter.shankDiameter <= 0)
        throw core::UsageError("simulation cutter: shank diameter must be > 0 mm");
    if (!std::isfinite(shankLength) || shankLength <= 0)
        throw core::UsageError("simulation: shank length must be > 0 mm");
    if (!finite(from) || !finite(to)) throw core::UsageError("simulation: move end is not finite");
    const double Rs = cutter.shankDiameter / 2;
    const double base = cutter.fluteLength;
    if (!frame.toStock && axisDistanceBound(from.y, to.y, std::min(from.z, to.z) + base,
                                            std::max(from.z, to.z) + base + shankLength, Rs) >= s.materialRadius_)
        return pc;
    if (frame.toStock && std::min(from.z, to.z) + base >= workTop(s, frame)) return pc;
    const double h = s.h_;
    // As in prepareCut(): a move without A motion is one exact step.
    const bool rotates = !frame.toStock && from.a != to.a;
    const double maxStep =
        rotates ? std::max(2 * cutter.shankDiameter, 8 * h) : std::numeric_limits<double>::infinity();
    const auto steps = splitMove(from, to, base + shankLength + Rs, h, maxStep, frame);
    pc.active = true;
    pc.primBegin = prims.size();
    for (const Step& st : steps) {
        const std::size_t first = prims.size();
        sweptCylinders(st, base, base + shankLength, Rs, h / 2, prims);
        prims.erase(std::remove_if(prims.begin() + static_cast<std::ptrdiff_t>(first), prims.end(),
                                   [&](const Primitive& p) { return beyondMaterialRadius(s, p); }),
                    prims.end());
    }
    pc.primEnd = prims.size();
    return pc;
}

void DexelAccess::contactPart(const DexelStock& s, const Primitive* prims, std::size_t count, int stride, int d,
                              int rowClass, int classes, std::vector<std::pair<std::size_t, Span>>& hits,
                              std::vector<std::pair<std::size_t, double>>& out)
{
    // Union of the steps' ray intervals, then measured against the material.
    hits.clear();
    for (std::size_t k = 0; k < count; ++k) {
        const Primitive& p = prims[k];
        LazyCylinderRays cyl(p.cyl, d);
        forRaysInBox(
            s, sweptCylinderBox(p.cyl),
            [&](int dd, std::size_t ray, const Vec3& o, double tLo, double tHi) {
                const IntervalList& list = s.rays_[dd][ray];
                if (!meets(list, tLo, tHi)) return 0.0;
                // A span whose cheap superset misses the material adds nothing to the
                // union's overlap with it (the overlap's terms stay the same): skip it.
                if (!cyl.mayMeet(list, o, tLo, tHi)) return 0.0;
                const Span sp = cyl.exact.span(o, tLo, tHi);
                if (!sp.empty()) hits.emplace_back(ray, sp);
                return 0.0;
            },
            /*parallel=*/false, stride, &p, nullptr, d, rowClass, nullptr, classes);
    }
    // The order of equal (ray, lo) pairs does not matter: the merged spans are the same.
    std::sort(hits.begin(), hits.end(), [](const auto& x, const auto& y) {
        return x.first != y.first ? x.first < y.first : x.second.lo < y.second.lo;
    });
    for (std::size_t b = 0; b < hits.size();) {
        std::size_t e = b;
        Span cur = hits[b].second;
        for (e = b + 1; e < hits.size() && hits[e].first == hits[b].first; ++e) {
            if (hits[e].second.lo <= cur.hi) cur.hi = std::max(cur.hi, hits[e].second.hi);
            else {
                out.emplace_back(hits[b].first, overlapLength(s.rays_[d][hits[b].first], cur.lo, cur.hi));
                cur = hits[e].second;
            }
        }
        out.emplace_back(hits[b].first, overlapLength(s.rays_[d][hits[b].first], cur.lo, cur.hi));
        b = e;
    }
}

double DexelAccess::collisionImpl(const DexelStock& s, const SimCutter& cutter, double shankLength,
                                  const gcode::Vec4& from, const gcode::Vec4& to, const StepFrame& frame,
                                  double sampleSpacing)
{
    std::vector<Primitive> prims;
    const PreparedContact pc = prepareContact(s, cutter, shankLength, from, to, frame, sampleSpacing, prims);
    if (!pc.active) return 0.0;
    std::vector<std::pair<std::size_t, Span>> hits;
    std::vector<std::pair<std::size_t, double>> out;
    double length = 0.0;
    for (int d = 0; d < 3; ++d) {
        out.clear();
        contactPart(s, prims.data() + pc.primBegin, pc.primEnd - pc.primBegin, pc.stride, d, 0, 1, hits, out);
        for (const auto& rv : out) length += rv.second;
    }
    const int stride = pc.stride;
    return length * s.h_ * s.h_ * stride * stride / 3.0;
}

std::vector<DexelStock::SimOutcome> DexelAccess::simulateImpl(DexelStock& s, const std::vector<DexelStock::SimMove>& moves)
{
    const std::size_t n = moves.size();
    std::vector<DexelStock::SimOutcome> result(n);
    if (n == 0) return result;
    // 1. Every move's primitives, in chunks of moves prepared concurrently (each chunk
    // its own list, then joined in move order: the same list as a serial pass). A bad
    // move throws before anything is cut.
    std::vector<Primitive> prims;
    std::vector<std::pair<std::size_t, std::size_t>> cuts(n);
    std::vector<std::array<PreparedContact, 2>> contacts(n);
    {
        constexpr std::size_t kChunk = 256;
        const std::size_t chunks = (n + kChunk - 1) / kChunk;
        std::vector<std::vector<Primitive>> chunkPrims(chunks);
        std::vector<std::exception_ptr> chunkError(chunks);
        auto prepareChunk = [&](std::size_t ch) {
            std::vector<Primitive>& local = chunkPrims[ch];
            try {
                for (std::size_t i = ch * kChunk; i < std::min(n, (ch + 1) * kChunk); ++i) {
                    const DexelStock::SimMove& m = moves[i];
                    if (!m.cutter) throw core::UsageError("simulation: a move without a cutter");
                    if (m.contactCount < 0 || m.contactCount > 2)
                        throw core::UsageError("simulation: a move has 0 to 2 contact checks");
                    Eigen::Matrix3d toStock;
                    StepFrame frame;
                    if (m.fixedFrame) frame = fixedFrame(m.stockToWorkRotation, m.offset, toStock);
                    const gcode::Vec4 from = m.fixedFrame ? noA(m.from) : m.from, to = m.fixedFrame ? noA(m.to) : m.to;
                    cuts[i].first = local.size();  // chunk-relative until the join
                    prepareCut(s, *m.cutter, from, to, m.chordTolerance, frame, local);
                    cuts[i].second = local.size();
                    for (int j = 0; j < m.contactCount; ++j) {
                        const auto& c = m.contacts[static_cast<std::size_t>(j)];
                        contacts[i][static_cast<std::size_t>(j)] =
                            prepareContact(s, c.part, c.length, from, to, frame, c.sampleSpacing, local);
                    }
                }
            } catch (...) {
                chunkError[ch] = std::current_exception();
            }
        };
        if (chunks > 1)
            tbb::parallel_for(std::size_t{0}, chunks, prepareChunk);
        else if (chunks == 1)
            prepareChunk(0);
        for (const auto& e : chunkError)  // the first bad move's error, as a serial pass gives
            if (e) std::rethrow_exception(e);
        std::size_t size = 0;
        for (const auto& c : chunkPrims) size += c.size();
        prims.reserve(size);
        for (std::size_t ch = 0; ch < chunks; ++ch) {
            const std::size_t base = prims.size();
            for (std::size_t i = ch * kChunk; i < std::min(n, (ch + 1) * kChunk); ++i) {
                cuts[i].first += base;
                cuts[i].second += base;
                for (auto& pc : contacts[i]) {
                    pc.primBegin += base;
                    pc.primEnd += base;
                }
            }
            prims.insert(prims.end(), chunkPrims[ch].begin(), chunkPrims[ch].end());
        }
    }
    // 2. Rows of each cut primitive per grid, and where its row sums go.
    std::vector<std::array<std::pair<int, int>, 3>> rows(prims.size());
    std::vector<std::array<std::size_t, 3>> offsets(prims.size());
    std::size_t total = 0;
    double work = 0.0;  // rays in the cut primitives' boxes: small batches are not worth the tasks
    constexpr int parts = 3 * kClasses;
    // Rays in each part's share of the boxes (cuts, and contacts at their stride): the
    // parts start longest first, which keeps the two cores busy to the batch's end.
    std::array<double, parts> partWork{};
    auto addRows = [&](int d, const std::pair<int, int>& r, double cols) {
        for (int b2 = r.first / kBrick; r.first <= r.second && b2 <= r.second / kBrick; ++b2) {
            const int lo = std::max(r.first, b2 * kBrick), hi = std::min(r.second, b2 * kBrick + kBrick - 1);
            partWork[static_cast<std::size_t>(d * kClasses + b2 % kClasses)] += cols * (hi - lo + 1);
        }
    };
    for (std::size_t i = 0; i < n; ++i) {
        for (std::size_t k = cuts[i].first; k < cuts[i].second; ++k) {
            const core::BoundingBox box = boxOf(prims[k]);
            for (int d = 0; d < 3; ++d) {
                rows[k][d] = boxRows(s, box, d);
                const auto cols = range(s, p1(d), box.min[p1(d)], box.max[p1(d)]);
                const int nr = std::max(0, rows[k][d].second - rows[k][d].first + 1);
                const double nc = std::max(0.0, static_cast<double>(cols.second - cols.first + 1));
                work += nc * nr;
                addRows(d, rows[k][d], nc);
                offsets[k][d] = total;
                total += static_cast<std::size_t>(nr);
            }
        }
        for (int j = 0; j < moves[i].contactCount; ++j) {
            const PreparedContact& pc = contacts[i][static_cast<std::size_t>(j)];
            if (!pc.active) continue;
            work += 2000.0;
            const double perRay = 1.0 / (static_cast<double>(pc.stride) * pc.stride);
            for (std::size_t k = pc.primBegin; k < pc.primEnd; ++k) {
                const core::BoundingBox box = boxOf(prims[k]);
                for (int d = 0; d < 3; ++d) {
                    const auto cols = range(s, p1(d), box.min[p1(d)], box.max[p1(d)]);
                    addRows(d, boxRows(s, box, d), perRay * std::max(0.0, static_cast<double>(cols.second - cols.first + 1)));
                }
            }
        }
    }
    std::vector<double> rowSums(total, 0.0);
    // 3. The parts, each over the whole batch in move order: the cut, then the contacts
    // (which thus see the material right after their move's cut on every ray).
    std::array<std::vector<std::pair<std::size_t, double>>, parts> contactOut;
    std::array<std::vector<std::pair<std::size_t, std::size_t>>, parts> contactRange;
    auto runPart = [&](int part) {
        const int d = part / kClasses, c = part % kClasses;
        std::vector<std::pair<std::size_t, Span>> hits;
        auto& out = contactOut[static_cast<std::size_t>(part)];
        auto& rng = contactRange[static_cast<std::size_t>(part)];
        out.clear();
        rng.assign(2 * n, {0, 0});
        for (std::size_t i = 0; i < n; ++i) {
            for (std::size_t k = cuts[i].first; k < cuts[i].second; ++k)
                if (rowsMeetClass(rows[k][d], c))
                    cutPrimitive(s, prims[k], d, c, rowSums.data() + offsets[k][d], kClasses);
            for (int j = 0; j < moves[i].contactCount; ++j) {
                const PreparedContact& pc = contacts[i][static_cast<std::size_t>(j)];
                const std::size_t begin = out.size();
                if (pc.active)
                    contactPart(s, prims.data() + pc.primBegin, pc.primEnd - pc.primBegin, pc.stride, d, c, kClasses,
                                hits, out);
                rng[2 * i + static_cast<std::size_t>(j)] = {begin, out.size()};
            }
        }
    };
    if (work < 6000.0) {
        for (int part = 0; part < parts; ++part) runPart(part);
    } else {
        // Greedy list scheduling, longest part first: each worker takes the next part of
        // the order. Which thread runs a part does not change its figures.
        std::array<int, parts> order;
        for (int p = 0; p < parts; ++p) order[static_cast<std::size_t>(p)] = p;
        std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
            return partWork[static_cast<std::size_t>(a)] > partWork[static_cast<std::size_t>(b)];
        });
        std::atomic<int> next{0};
        const int workers = std::clamp(tbb::this_task_arena::max_concurrency(), 1, parts);
        tbb::parallel_for(0, workers, [&](int) {
            for (int q = next.fetch_add(1); q < parts; q = next.fetch_add(1)) runPart(order[static_cast<std::size_t>(q)]);
        }, tbb::simple_partitioner());
    }
    // 4. Per move, the sums in the order of a serial sweep: per grid and primitive the rows
    // in row order, the primitives in order, the grids in order; a contact's rays in ray
    // order (merging the parts of each grid). Independent of the thread count.
    for (std::size_t i = 0; i < n; ++i) {
        std::array<double, 3> removed{0.0, 0.0, 0.0};
        for (int d = 0; d < 3; ++d)
            for (std::size_t k = cuts[i].first; k < cuts[i].second; ++k) {
                double sum = 0.0;
                for (int i2 = rows[k][d].first; i2 <= rows[k][d].second; ++i2)
                    sum += rowSums[offsets[k][d] + static_cast<std::size_t>(i2 - rows[k][d].first)];
                removed[d] += sum;
            }
        result[i].removed = (removed[0] + removed[1] + removed[2]) * s.h_ * s.h_ / 3.0;
        for (int j = 0; j < moves[i].contactCount; ++j) {
            const PreparedContact& pc = contacts[i][static_cast<std::size_t>(j)];
            if (!pc.active) continue;
            double length = 0.0;
            for (int d = 0; d < 3; ++d) {
                std::array<std::size_t, kClasses> at, end;
                for (int c = 0; c < kClasses; ++c) {
                    const auto& r = contactRange[static_cast<std::size_t>(d * kClasses + c)][2 * i + static_cast<std::size_t>(j)];
                    at[static_cast<std::size_t>(c)] = r.first;
                    end[static_cast<std::size_t>(c)] = r.second;
                }
                for (;;) {
                    int best = -1;
                    std::size_t bestRay = 0;
                    for (int c = 0; c < kClasses; ++c) {
                        const auto cc = static_cast<std::size_t>(c);
                        if (at[cc] == end[cc]) continue;
                        const std::size_t ray = contactOut[static_cast<std::size_t>(d * kClasses + c)][at[cc]].first;
                        if (best < 0 || ray < bestRay) {
                            best = c;
                            bestRay = ray;
                        }
                    }
                    if (best < 0) break;
                    const auto bc = static_cast<std::size_t>(best);
                    length += contactOut[static_cast<std::size_t>(d * kClasses + best)][at[bc]].second;
                    ++at[bc];
                }
            }
            const int stride = pc.stride;
            result[i].contact[static_cast<std::size_t>(j)] = length * s.h_ * s.h_ * stride * stride / 3.0;
        }
    }
    return result;
}

std::vector<DexelStock::SimOutcome> DexelStock::simulate(const std::vector<SimMove>& moves)
{
    return DexelAccess::simulateImpl(*this, moves);
}

double DexelStock::cut(const SimCutter& cutter, const gcode::Vec4& from, const gcode::Vec4& to, double chordTolerance)
{
    SimMove m;
    m.cutter = &cutter;
    m.from = from;
    m.to = to;
    m.chordTolerance = chordTolerance;
    return DexelAccess::simulateImpl(*this, {m}).front().removed;
}

double DexelStock::cut(const SimCutter& cutter, const Vec3& from, const Vec3& to,
                       const Eigen::Matrix3d& stockToWorkRotation, const Vec3& offset, double chordTolerance)
{
    SimMove m;
    m.cutter = &cutter;
    m.from = noA(from);
    m.to = noA(to);
    m.fixedFrame = true;
    m.stockToWorkRotation = stockToWorkRotation;
    m.offset = offset;
    m.chordTolerance = chordTolerance;
    return DexelAccess::simulateImpl(*this, {m}).front().removed;
}

double DexelStock::collisionVolume(const SimCutter& cutter, double shankLength, const gcode::Vec4& from,
                                   const gcode::Vec4& to, double sampleSpacing) const
{
    return DexelAccess::collisionImpl(*this, cutter, shankLength, from, to, {}, sampleSpacing);
}

double DexelStock::collisionVolume(const SimCutter& cutter, double shankLength, const Vec3& from, const Vec3& to,
                                   const Eigen::Matrix3d& stockToWorkRotation, const Vec3& offset,
                                   double sampleSpacing) const
{
    Eigen::Matrix3d toStock;
    const StepFrame frame = fixedFrame(stockToWorkRotation, offset, toStock);
    return DexelAccess::collisionImpl(*this, cutter, shankLength, noA(from), noA(to), frame, sampleSpacing);
}

namespace {

/// floor(num / den) for den > 0, bit for bit, mostly by a multiplication with inv =
/// 1 / den: num * inv and the rounded quotient differ by a few ulps, so their floors can
/// only differ when the quotient lies within 1e-9 (relative) of an integer, and then the
/// division decides.
double floorDiv(double num, double den, double inv)
{
    const double q = num * inv, f = std::floor(q);
    const double frac = q - f;
    if (frac > 1e-9 * (1.0 + std::abs(q)) && frac < 1.0 - 1e-9 * (1.0 + std::abs(q))) return f;
    return std::floor(num / den);
}

} // namespace

bool DexelStock::isMaterial(const Vec3& p) const
{
    // The cell of p along each axis (the nearest ray of each grid).
    const double inv = 1.0 / h_;
    std::array<double, 3> f;
    for (int a = 0; a < 3; ++a) f[a] = floorDiv(p[a] - origin_[a], h_, inv);
    auto vote = [&](int d) {
        const int a1 = DexelAccess::p1(d), a2 = DexelAccess::p2(d);
        const double f1 = f[a1], f2 = f[a2];
        if (f1 < 0 || f2 < 0 || f1 >= n_[a1] || f2 >= n_[a2]) return false;
        return containsPoint(ray(d, static_cast<int>(f1), static_cast<int>(f2)), p[d]);
    };
    // Majority of three: when the first two agree the third cannot change it.
    const bool v0 = vote(0), v1 = vote(1);
    if (v0 == v1) return v0;
    return vote(2);
}

double DexelStock::axisField(int d, const Vec3& p, double clamp) const
{
    const int a1 = DexelAccess::p1(d), a2 = DexelAccess::p2(d);
    const double u1 = (p[a1] - origin_[a1]) / h_ - 0.5, u2 = (p[a2] - origin_[a2]) / h_ - 0.5;
    const double f1 = std::floor(u1), f2 = std::floor(u2);
    const double w1 = u1 - f1, w2 = u2 - f2;
    double value = 0.0;
    for (int k = 0; k < 4; ++k) {
        const double j1 = f1 + (k & 1), j2 = f2 + (k >> 1);
        const double w = ((k & 1) ? w1 : 1 - w1) * ((k >> 1) ? w2 : 1 - w2);
        double v = -clamp;
        if (j1 >= 0 && j2 >= 0 && j1 < n_[a1] && j2 < n_[a2])
            v = signedRayDistance(ray(d, static_cast<int>(j1), static_cast<int>(j2)), p[d], clamp);
        value += w * v;
    }
    return value;
}

double DexelStock::volume() const
{
    double length = 0.0;
    for (int d = 0; d < 3; ++d)
        for (const IntervalList& l : rays_[d])
            for (const Interval& iv : l) length += static_cast<double>(iv.hi) - iv.lo;
    return length * h_ * h_ / 3.0;
}

std::size_t DexelStock::memoryBytes() const
{
    std::size_t bytes = sizeof(*this);
    for (int d = 0; d < 3; ++d) {
        bytes += rays_[d].capacity() * sizeof(IntervalList);
        for (const IntervalList& l : rays_[d]) bytes += l.heapBytes();
    }
    return bytes;
}

std::size_t DexelStock::intervalCount() const
{
    std::size_t n = 0;
    for (int d = 0; d < 3; ++d)
        for (const IntervalList& l : rays_[d]) n += l.size();
    return n;
}

// ---------------------------------------------------------------------------------------
// Meshing: marching tetrahedra over nodes on the X rays.

core::Mesh DexelStock::mesh(double cellSize, core::Progress& progress) const
{
    if (!std::isfinite(cellSize) || cellSize < h_ * (1 - 1e-9))
        throw core::UsageError("dexel stock mesh: cell size must be >= the resolution (" + std::to_string(h_) + " mm)");
    const int m = std::max(1, static_cast<int>(std::lround(cellSize / h_)));
    const double c = m * h_;
    // Nodes I in [0, N) sit on rays m I; nodes -1 and N are outside (virtual).
    std::array<long, 3> N;
    for (int a = 0; a < 3; ++a) N[a] = (n_[a] - 1) / m + 1;
    auto inRange = [&](long I, long J, long K) { return I >= 0 && J >= 0 && K >= 0 && I < N[0] && J < N[1] && K < N[2]; };
    auto xRay = [&](long J, long K) -> const IntervalList* {
        if (J < 0 || K < 0 || J >= N[1] || K >= N[2]) return nullptr;
        return &ray(0, static_cast<int>(m * J), static_cast<int>(m * K));
    };
    auto pos = [&](long I, long J, long K) {
        return Vec3(DexelAccess::nodeCoord(*this, 0, I, m), DexelAccess::nodeCoord(*this, 1, J, m),
                    DexelAccess::nodeCoord(*this, 2, K, m));
    };
    auto state = [&](long I, long J, long K) {
        if (!inRange(I, J, K)) return false;
        return containsPoint(*xRay(J, K), DexelAccess::nodeCoord(*this, 0, I, m));
    };
    // The ray through node (I, J, K) along axis d.
    auto nodeRay = [&](int d, long I, long J, long K) -> const IntervalList& {
        const long idx[3] = {I, J, K};
        return ray(d, static_cast<int>(m * idx[DexelAccess::p1(d)]), static_cast<int>(m * idx[DexelAccess::p2(d)]));
    };
    // Distance estimate: for a plane at distance D with normal n the dexels meet it at
    // D / |n_i|, and sum_i (n_i / D)^2 = 1 / D^2. Rays that disagree with the node's state
    // say the surface is right there.
    auto field = [&](long I, long J, long K) {
        if (!inRange(I, J, K)) return -c;
        const bool in = state(I, J, K);
        const Vec3 p = pos(I, J, K);
        double inv = 0.0;
        for (int d = 0; d < 3; ++d) {
            const double sd = signedRayDistance(nodeRay(d, I, J, K), p[d], c);
            const double dist = (sd > 0) == in ? std::max(std::abs(sd), 1e-3 * c) : 1e-3 * c;
            inv += 1.0 / (dist * dist);
        }
        const double D = 1.0 / std::sqrt(inv);
        return in ? D : -D;
    };

    core::Mesh out;
    std::unordered_map<std::uint64_t, core::Index> edgeVertex;
    const std::uint64_t strideI = static_cast<std::uint64_t>(N[0] + 2);
    const std::uint64_t strideJ = strideI * static_cast<std::uint64_t>(N[1] + 2);
    auto nodeId = [&](long I, long J, long K) {
        return static_cast<std::uint64_t>(I + 1) + strideI * static_cast<std::uint64_t>(J + 1) +
               strideJ * static_cast<std::uint64_t>(K + 1);
    };
    struct Node {
        long I, J, K;
        bool in;
        double f;
    };
    // Vertex on the edge between corner nodes lo (bits subset) and hi of one cube.
    auto edgePoint = [&](const Node& a, const Node& b, int loCorner, int delta, const Node& lo) {
        const std::uint64_t key = nodeId(lo.I, lo.J, lo.K) * 8 + static_cast<std::uint64_t>(delta);
        (void)loCorner;
        const auto found = edgeVertex.find(key);
        if (found != edgeVertex.end()) return found->second;
        const Vec3 pa = pos(a.I, a.J, a.K), pb = pos(b.I, b.J, b.K);
        double lambda = std::clamp(a.f / (a.f - b.f), 0.0, 1.0);
        // Axis-aligned edges lie on a dexel: use its exact end when it has one there.
        if (delta == 1 || delta == 2 || delta == 4) {
            const int d = delta == 1 ? 0 : delta == 2 ? 1 : 2;
            const Node& base = inRange(a.I, a.J, a.K) ? a : b;
            if (inRange(base.I, base.J, base.K)) {
                const IntervalList& r = nodeRay(d, base.I, base.J, base.K);
                const double ta = pa[d], tb = pb[d];
                const double guess = ta + lambda * (tb - ta);
                double best = std::numeric_limits<double>::infinity();
                for (const Interval& iv : r)
                    for (double t : {static_cast<double>(iv.lo), static_cast<double>(iv.hi)})
                        if ((t - ta) * (t - tb) <= 0 && std::abs(t - guess) < std::abs(best - guess)) best = t;
                if (std::isfinite(best)) lambda = (best - ta) / (tb - ta);
            }
        }
        const core::Index v = out.addVertex(pa + lambda * (pb - pa));
        edgeVertex.emplace(key, v);
        return v;
    };

    // Kuhn split: 6 tetrahedra (0, e_a, e_a + e_b, 7) over the axis permutations.
    static constexpr int kTets[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7},
                                        {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};
    auto processCube = [&](long I, long J, long K) {
        Node nodes[8];
        bool anyIn = false, anyOut = false;
        for (int cnr = 0; cnr < 8; ++cnr) {
            Node& nd = nodes[cnr];
            nd.I = I + (cnr & 1);
            nd.J = J + ((cnr >> 1) & 1);
            nd.K = K + ((cnr >> 2) & 1);
            nd.in = state(nd.I, nd.J, nd.K);
            (nd.in ? anyIn : anyOut) = true;
        }
        if (!anyIn || !anyOut) return;
        for (Node& nd : nodes) nd.f = field(nd.I, nd.J, nd.K);
        auto vtx = [&](int ca, int cb) {  // corners ca, cb of the cube, ca subset of cb or vice versa
            const int lo = (ca & cb) == ca ? ca : cb, hi = lo == ca ? cb : ca;
            const Node& a = nodes[ca];
            const Node& b = nodes[cb];
            return edgePoint(a.in ? a : b, a.in ? b : a, lo, hi ^ lo, nodes[lo]);
        };
        auto cornerPos = [&](int cnr) { return pos(nodes[cnr].I, nodes[cnr].J, nodes[cnr].K); };
        for (const auto& tet : kTets) {
            int ins[4], outs[4], ni = 0, no = 0;
            for (int v : tet) (nodes[v].in ? ins[ni++] : outs[no++]) = v;
            if (ni == 0 || no == 0) continue;
            if (ni == 1 || no == 1) {
                const int apex = ni == 1 ? ins[0] : outs[0];
                const int* others = ni == 1 ? outs : ins;
                core::Index t[3] = {vtx(apex, others[0]), vtx(apex, others[1]), vtx(apex, others[2])};
                // Orientation from the node positions (sign independent of where on the
                // edges the vertices lie): normal away from the inside.
                const Vec3 p = cornerPos(apex);
                const double det = (cornerPos(others[0]) - p)
                                       .dot((cornerPos(others[1]) - p).cross(cornerPos(others[2]) - p));
                const bool awayFromApex = det > 0;
                if (awayFromApex != (ni == 1)) std::swap(t[1], t[2]);
                out.addTriangle(t[0], t[1], t[2]);
            } else {
                const int i0 = ins[0], i1 = ins[1], o0 = outs[0], o1 = outs[1];
                core::Index q[4] = {vtx(i0, o0), vtx(i0, o1), vtx(i1, o1), vtx(i1, o0)};
                const Vec3 m0 = 0.5 * (cornerPos(i0) + cornerPos(o0)), m1 = 0.5 * (cornerPos(i0) + cornerPos(o1));
                const Vec3 m2 = 0.5 * (cornerPos(i1) + cornerPos(o1)), m3 = 0.5 * (cornerPos(i1) + cornerPos(o0));
                const Vec3 normal = (m2 - m0).cross(m3 - m1);
                const Vec3 dir = cornerPos(o0) + cornerPos(o1) - cornerPos(i0) - cornerPos(i1);
                if (normal.dot(dir) < 0) std::swap(q[1], q[3]);
                out.addTriangle(q[0], q[1], q[2]);
                out.addTriangle(q[0], q[2], q[3]);
            }
        }
    };

    // Candidate cubes per column of 4 X lines: those where a line changes state, and the
    // runs where the lines disagree.
    std::vector<long> events, cubes;
    std::vector<std::pair<long, long>> runs[4];
    for (long K = -1; K < N[2]; ++K) {
        progress.report(static_cast<double>(K + 1) / static_cast<double>(N[2] + 1), "meshing");
        for (long J = -1; J < N[1]; ++J) {
            events.clear();
            bool anyMaterial = false;
            for (int l = 0; l < 4; ++l) {
                runs[l].clear();
                const IntervalList* r = xRay(J + (l & 1), K + (l >> 1));
                if (!r) continue;
                for (const Interval& iv : *r) {
                    // First and last node inside [lo, hi], by the very test state() uses.
                    long a = static_cast<long>(std::ceil((iv.lo - origin_[0]) / c - 0.5 / m));
                    long b = static_cast<long>(std::floor((iv.hi - origin_[0]) / c - 0.5 / m));
                    auto x = [&](long I) { return DexelAccess::nodeCoord(*this, 0, I, m); };
                    while (x(a - 1) >= iv.lo) --a;
                    while (x(a) < iv.lo) ++a;
                    while (x(b + 1) <= iv.hi) ++b;
                    while (x(b) > iv.hi) --b;
                    const long aa = std::max(a, 0L), bb = std::min(b, N[0] - 1);
                    if (aa > bb) continue;
                    runs[l].emplace_back(aa, bb);
                    events.push_back(aa);
                    events.push_back(bb + 1);
                    anyMaterial = true;
                }
            }
            if (!anyMaterial) continue;
            std::sort(events.begin(), events.end());
            events.erase(std::unique(events.begin(), events.end()), events.end());
            auto lineState = [&](int l, long I) {
                for (const auto& [a, b] : runs[l])
                    if (I >= a && I <= b) return true;
                return false;
            };
            cubes.clear();
            for (std::size_t e = 0; e < events.size(); ++e) {
                cubes.push_back(events[e] - 1);
                if (e + 1 < events.size()) {
                    const long s0 = events[e], s1 = events[e + 1];
                    bool in = false, out2 = false;
                    for (int l = 0; l < 4; ++l) (lineState(l, s0) ? in : out2) = true;
                    if (in && out2)
                        for (long I = s0; I + 1 < s1; ++I) cubes.push_back(I);
                }
            }
            std::sort(cubes.begin(), cubes.end());
            cubes.erase(std::unique(cubes.begin(), cubes.end()), cubes.end());
            for (long I : cubes)
                if (I >= -1 && I < N[0]) processCube(I, J, K);
        }
    }
    progress.report(1.0, "meshing");
    out.units = core::Unit::Millimetre;
    return out;
}

// ---------------------------------------------------------------------------------------
// Deviation

std::vector<double> signedDeviation(const DexelStock& stock, const core::Mesh& model, double maxDistance,
                                    core::Progress& progress)
{
    if (!std::isfinite(maxDistance) || maxDistance <= 0)
        throw core::UsageError("deviation: maximum distance must be > 0 mm");
    model.validate("model");
    std::vector<Vec3> normals(model.vertexCount(), Vec3::Zero());
    for (std::size_t f = 0; f < model.faceCount(); ++f) {
        const Vec3 n = model.faceVectorArea(f);
        for (core::Index v : model.face(f)) normals[v] += n;
    }
    const double h = stock.resolution();
    const double clamp = 2 * h, step = h / 2;
    std::vector<double> result(model.vertexCount(), 0.0);
    progress.report(0.0, "deviation");
    const std::size_t n = model.vertexCount();
    const std::size_t chunk = 4096;
    for (std::size_t begin = 0; begin < n; begin += chunk * 16) {
        const std::size_t end = std::min(n, begin + chunk * 16);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end, 256), [&](const tbb::blocked_range<std::size_t>& r) {
            for (std::size_t v = r.begin(); v != r.end(); ++v) {
                const double len = normals[v].norm();
                if (!(len > 0)) continue;
                const Vec3 nrm = normals[v] / len;
                int d = 0;
                nrm.cwiseAbs().maxCoeff(&d);
                const Vec3& p = model.vertices[v];
                auto f = [&](double lambda) { return stock.axisField(d, p + lambda * nrm, clamp); };
                const bool inside = f(0.0) >= 0;
                // Leftover: walk outward until the material ends; gouge: walk inward until it starts.
                const double dir = inside ? 1.0 : -1.0;
                double prev = 0.0, found = maxDistance;
                bool hit = false;
                for (double lambda = step;; lambda += step) {
                    const double l = std::min(lambda, maxDistance);
                    if ((f(dir * l) >= 0) != inside) {
                        double a = prev, b = l;
                        for (int it = 0; it < 30; ++it) {
                            const double mid = 0.5 * (a + b);
                            ((f(dir * mid) >= 0) == inside ? a : b) = mid;
                        }
                        found = 0.5 * (a + b);
                        hit = true;
                        break;
                    }
                    prev = l;
                    if (l >= maxDistance) break;
                }
                result[v] = dir * (hit ? found : maxDistance);
            }
        });
        progress.report(static_cast<double>(end) / static_cast<double>(n), "deviation");
    }
    return result;
}

} // namespace fresa::cam
