// Fresa — the drop-cutter's per-triangle arithmetic, shared by DropCutter (drop_cutter.cpp) and the rotary line index (radial_index.cpp).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Internal to the cam module (not installed). Both indexes must give the same heights bit for
// bit (the rotary finishing's G-code does not depend on which one answered), so they run
// this one copy of the packed triangle, the cutter constants and the contact tests.
#pragma once

#include "fresa/cam/drop_cutter.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>

namespace fresa::cam::contact {

constexpr double kInf = std::numeric_limits<double>::infinity();

inline std::string num(double v)
{
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    return buf;
}

/// One fan triangle, packed for the query (152 bytes).
struct Tri {
    double ax, ay, az, bx, by, bz, cx, cy, cz;  ///< vertices, mm
    double nx, ny, nz, d;                       ///< unit plane normal with nz >= 0 (0: no facet), d = n.a
    double nxyLen;                              ///< |(nx, ny)|
    double xmin, xmax, ymin, ymax;              ///< XY bounding box, mm
};

/// A cell entry: the triangle's top Z rounded up to float (a conservative bound) and its index.
struct Entry {
    float top;
    std::uint32_t tri;
};

/// Cutter constants of one query.
struct Query {
    CutterShape shape;
    double R, r, a;  ///< radius, corner radius, flat radius a = R - r (mm)
    double R2, r2;
    double x, y;     ///< axis position
};

/// f(rho) of the header: the height of the cutter's lower surface above its tip.
inline double profile(const Query& q, double rho2)
{
    switch (q.shape) {
    case CutterShape::Flat: return 0.0;
    case CutterShape::Ball: return q.R - std::sqrt(std::max(0.0, q.R2 - rho2));
    case CutterShape::Bull: {
        const double rho = std::sqrt(rho2);
        if (rho <= q.a) return 0.0;
        const double u = rho - q.a;
        return q.r - std::sqrt(std::max(0.0, q.r2 - u * u));
    }
    }
    return 0.0;
}

inline double vertexContact(const Query& q, double vx, double vy, double vz)
{
    const double dx = vx - q.x, dy = vy - q.y;
    const double rho2 = dx * dx + dy * dy;
    if (rho2 > q.R2) return -kInf;
    return vz - profile(q, rho2);
}

/// Bull: contact height along an edge, g(t) = z0 + t ez - f(rho(t)), maximised over
/// [tlo, thi] (inside the disc). g is concave; bisection on the sign of g'.
inline double bullEdge(const Query& q, double wx, double wy, double z0, double ex, double ey, double ez, double tlo,
                double thi)
{
    auto value = [&](double t) {
        const double px = wx + t * ex, py = wy + t * ey;
        return z0 + t * ez - profile(q, px * px + py * py);
    };
    // g'(t) = ez - f'(rho) (p . e) / rho, with f'(rho) = (rho - a) / sqrt(r^2 - (rho - a)^2) beyond a.
    auto slope = [&](double t) {
        const double px = wx + t * ex, py = wy + t * ey;
        const double rho = std::sqrt(px * px + py * py);
        if (rho <= q.a) return ez;
        const double u = rho - q.a;
        const double s2 = q.r2 - u * u;
        const double dot = px * ex + py * ey;
        if (s2 <= 0.0) return dot > 0.0 ? -kInf : (dot < 0.0 ? kInf : ez);
        return ez - u / std::sqrt(s2) * dot / rho;
    };
    double slo = slope(tlo);
    if (slo <= 0.0) return value(tlo);
    double shi = slope(thi);
    if (shi >= 0.0) return value(thi);
    double glo = value(tlo), ghi = value(thi);
    for (int it = 0; it < 200; ++it) {
        // Concavity: the maximum lies under both tangents, g* <= g(lo) + g'(lo) w and g(hi) - g'(hi) w.
        const double w = thi - tlo;
        const double ub = std::min(glo + slo * w, ghi - shi * w);
        if (ub - std::max(glo, ghi) <= 1e-12) break;
        const double tm = 0.5 * (tlo + thi);
        if (tm <= tlo || tm >= thi) break;
        const double sm = slope(tm);
        const double gm = value(tm);
        if (sm > 0.0) {
            tlo = tm, slo = sm, glo = gm;
        } else if (sm < 0.0) {
            thi = tm, shi = sm, ghi = gm;
        } else {
            return gm;
        }
    }
    return std::max(glo, ghi);
}

/// Contact height of the cutter against one triangle, or -inf; `best` lets it skip work
/// that cannot beat the current best.
inline double triangleContact(const Query& q, const Tri& t, double best)
{
    double result = -kInf;
    // Facet: the cutter's point of contact with the plane (ball: c - R n; bull: c - a u - r n;
    // flat: c - R u, u the unit uphill-opposite direction (nx, ny)/|nxy|).
    if (t.nz > 1e-12) {
        const double tip = (t.d + q.r + q.a * t.nxyLen - t.nx * q.x - t.ny * q.y) / t.nz - q.r;
        if (tip > best) {
            double px = q.x - q.r * t.nx, py = q.y - q.r * t.ny;
            if (t.nxyLen > 1e-15) {
                px -= q.a * t.nx / t.nxyLen;
                py -= q.a * t.ny / t.nxyLen;
            }
            const double e0 = (t.bx - t.ax) * (py - t.ay) - (t.by - t.ay) * (px - t.ax);
            const double e1 = (t.cx - t.bx) * (py - t.by) - (t.cy - t.by) * (px - t.bx);
            const double e2 = (t.ax - t.cx) * (py - t.cy) - (t.ay - t.cy) * (px - t.cx);
            if ((e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0)) return tip;  // the maximum
        }
    }
    // Edges (their ends included); vertical or degenerate edges fall back to vertex tests.
    const double px[3] = {t.ax, t.bx, t.cx}, py[3] = {t.ay, t.by, t.cy}, pz[3] = {t.az, t.bz, t.cz};
    for (int k = 0; k < 3; ++k) {
        const int l = k == 2 ? 0 : k + 1;
        const double z0 = pz[k], ez = pz[l] - z0;
        if (std::max(z0, pz[l]) <= std::max(best, result)) continue;  // the tip never rises above the edge
        const double ex = px[l] - px[k], ey = py[l] - py[k];
        const double wx = px[k] - q.x, wy = py[k] - q.y;
        const double A = ex * ex + ey * ey;
        if (!(A > 1e-24)) {
            result = std::max(result, vertexContact(q, px[k], py[k], pz[k]));
            result = std::max(result, vertexContact(q, px[l], py[l], pz[l]));
            continue;
        }
        // Disc interval: |w + t e|^2 <= R^2.
        const double B = wx * ex + wy * ey;
        const double C = wx * wx + wy * wy - q.R2;
        const double disc = B * B - A * C;
        if (disc < 0.0) continue;
        const double tf = -B / A, half = std::sqrt(disc) / A;
        const double tlo = std::max(0.0, tf - half), thi = std::min(1.0, tf + half);
        if (tlo > thi) continue;
        double h;
        switch (q.shape) {
        case CutterShape::Flat: h = z0 + (ez > 0.0 ? thi : tlo) * ez; break;
        case CutterShape::Ball: {
            // Along the edge, s = XY arc length from the foot, the centre height is
            // z(s) + sqrt(Rp^2 - s^2), maximal at s = Rp m / sqrt(1 + m^2), m = ez / |exy|.
            const double ts = std::clamp(tf + half * ez / std::sqrt(A + ez * ez), tlo, thi);
            const double qx = wx + ts * ex, qy = wy + ts * ey;
            h = z0 + ts * ez + std::sqrt(std::max(0.0, q.R2 - qx * qx - qy * qy)) - q.R;
            break;
        }
        case CutterShape::Bull: {
            // Cheap bound first: highest end minus the profile at the nearest point.
            const double tn = std::clamp(tf, tlo, thi);
            const double nxp = wx + tn * ex, nyp = wy + tn * ey;
            const double ub = z0 + std::max(tlo * ez, thi * ez) - profile(q, nxp * nxp + nyp * nyp);
            if (ub <= std::max(best, result)) continue;
            h = bullEdge(q, wx, wy, z0, ex, ey, ez, tlo, thi);
            break;
        }
        default: h = -kInf;
        }
        result = std::max(result, h);
    }
    return result;
}

/// `z` rounded up to a float: a conservative bound of a triangle's top for the sorted lists.
inline float roundUpToFloat(double z)
{
    float f = static_cast<float>(z);
    if (static_cast<double>(f) < z) f = std::nextafter(f, std::numeric_limits<float>::infinity());
    return f;
}

/// The order of the sorted lists: top descending, then triangle index.
inline bool byTopDescending(const Entry& l, const Entry& r) { return l.top != r.top ? l.top > r.top : l.tri < r.tri; }

/// The constants of a query with `cutter` (validated: core::UsageError); x, y are set per query.
inline Query makeQuery(const Cutter& cutter)
{
    validateCutter(cutter);
    Query q{};
    q.shape = cutter.shape;
    q.R = 0.5 * cutter.diameter;
    q.r = cutter.shape == CutterShape::Flat ? 0.0 : cutter.shape == CutterShape::Ball ? q.R : cutter.cornerRadius;
    q.a = cutter.shape == CutterShape::Ball ? 0.0 : q.R - q.r;
    q.R2 = q.R * q.R;
    q.r2 = q.r * q.r;
    return q;
}

} // namespace fresa::cam::contact
