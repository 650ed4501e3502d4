// Fresa — detail recovery by constrained coordinate descent (seed A.3.4, eq. A.6).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/detail_recovery.hpp"

#include "fresa/core/error.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

namespace fresa::cam {

const core::ParamTable<DetailRecoveryParams>& detailRecoveryParamTable()
{
    static const core::ParamTable<DetailRecoveryParams> table{
        {"detail-recovery", &DetailRecoveryParams::enabled,
         "restore the details the prefilter removed, constrained to stay millable (seed A.3.4, eq. A.6)"},
        {"recovery-iterations", &DetailRecoveryParams::iterations, "", 1, 100000,
         "coordinate-descent sweeps of the detail recovery at most"},
        {"recovery-tolerance", &DetailRecoveryParams::tolerance, "mm", 0.0, 1.0,
         "the detail recovery stops when no vertex moved more than this in a sweep"}};
    return table;
}

namespace {

using core::Vec3;

/// One half-space g . v >= h of a vertex's sub-problem.
struct HalfSpace {
    Vec3 g;
    double h;
};

bool feasible(const std::vector<HalfSpace>& cs, const Vec3& v)
{
    for (const HalfSpace& c : cs) {
        const double scale = 1e-12 * (1 + std::abs(c.h) + c.g.norm() * v.norm());
        if (c.g.dot(v) < c.h - scale) return false;
    }
    return true;
}

/// argmin |v - p|^2 s.t. the half-spaces, by active-set enumeration (sizes 1 to 3). `current`
/// is feasible and is returned when no KKT point is found (degenerate constraints).
Vec3 project(const std::vector<HalfSpace>& cs, const Vec3& p, const Vec3& current)
{
    if (feasible(cs, p)) return p;
    Vec3 best = current;
    double bestDist = (current - p).squaredNorm();
    bool found = false;
    const auto consider = [&](const Vec3& v) {
        const double d = (v - p).squaredNorm();
        if (v.allFinite() && (!found || d < bestDist) && feasible(cs, v)) {
            best = v;
            bestDist = d;
            found = true;
        }
    };
    const std::size_t n = cs.size();
    for (std::size_t i = 0; i < n; ++i) {
        const Vec3& g = cs[i].g;
        const double gg = g.squaredNorm();
        if (gg <= 0) continue;
        const double lambda = (cs[i].h - g.dot(p)) / gg;
        if (lambda >= 0) consider(p + lambda * g);
    }
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j) {
            Eigen::Matrix<double, 3, 2> G;
            G << cs[i].g, cs[j].g;
            const Eigen::Matrix2d M = G.transpose() * G;
            if (std::abs(M.determinant()) <= 1e-14 * M.squaredNorm()) continue;
            const Eigen::Vector2d lambda = M.inverse() * (Eigen::Vector2d(cs[i].h, cs[j].h) - G.transpose() * p);
            if (lambda.minCoeff() >= 0) consider(p + G * lambda);
        }
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t j = i + 1; j < n; ++j)
            for (std::size_t k = j + 1; k < n; ++k) {
                Eigen::Matrix3d G;
                G << cs[i].g, cs[j].g, cs[k].g;
                const double det = G.determinant();
                if (std::abs(det) <= 1e-14 * std::pow(G.norm(), 3)) continue;
                const Vec3 v = G.transpose().inverse() * Vec3(cs[i].h, cs[j].h, cs[k].h);
                const Vec3 lambda = G.inverse() * (v - p);
                if (lambda.minCoeff() >= 0) consider(v);
            }
    if (found) return best;
    // No vertex of the active-set lattice: walk from the feasible point towards p as far as
    // every constraint allows.
    double t = 1;
    const Vec3 d = p - current;
    for (const HalfSpace& c : cs) {
        const double rate = c.g.dot(d);
        if (rate < 0) t = std::min(t, std::max(0.0, (c.h - c.g.dot(current)) / rate));
    }
    return current + t * d;
}

/// n_f . l of triangle (a, b, c): twice the projected area.
double facing(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& l) { return (b - a).cross(c - a).dot(l); }

} // namespace

DetailRecoveryResult recoverDetail(const core::Mesh& original, const core::Mesh& filtered,
                                   const std::vector<Vec3>& faceElevation, const DetailRecoveryParams& params,
                                   core::Progress& progress)
{
    if (params.iterations < 1) throw core::UsageError("--recovery-iterations must be at least 1");
    if (!(params.tolerance >= 0)) throw core::UsageError("--recovery-tolerance must be >= 0 mm");
    const std::size_t nv = filtered.vertexCount(), nf = filtered.faceCount();
    if (original.vertexCount() != nv || original.faceCount() != nf || original.faceIndices != filtered.faceIndices)
        throw core::InputError("detail recovery: the original and the filtered meshes must have the same faces");
    if (faceElevation.size() != nf)
        throw core::InputError("detail recovery: one elevation direction per face expected (" + std::to_string(nf) +
                               "), got " + std::to_string(faceElevation.size()));
    for (std::size_t f = 0; f < nf; ++f)
        if (filtered.faceSize(f) != 3) throw core::InputError("detail recovery: face " + std::to_string(f) + " is not a triangle");

    // Neighbours (sorted, unique) and incident faces of every vertex.
    std::vector<std::vector<core::Index>> neighbours(nv);
    std::vector<std::vector<std::uint32_t>> incident(nv);
    for (std::size_t f = 0; f < nf; ++f) {
        const core::Index* c = &filtered.faceIndices[filtered.faceStart[f]];
        for (int k = 0; k < 3; ++k) {
            incident[c[k]].push_back(static_cast<std::uint32_t>(f));
            neighbours[c[k]].push_back(c[(k + 1) % 3]);
            neighbours[c[k]].push_back(c[(k + 2) % 3]);
        }
    }
    for (auto& n : neighbours) {
        std::sort(n.begin(), n.end());
        n.erase(std::unique(n.begin(), n.end()), n.end());
    }
    // The target differential coordinates, delta(w) = w - mean of its neighbours (uniform).
    std::vector<Vec3> delta(nv, Vec3::Zero());
    for (std::size_t v = 0; v < nv; ++v) {
        if (neighbours[v].empty()) continue;
        Vec3 mean = Vec3::Zero();
        for (core::Index u : neighbours[v]) mean += original.vertices[u];
        delta[v] = original.vertices[v] - mean / static_cast<double>(neighbours[v].size());
    }

    DetailRecoveryResult r;
    r.restored = filtered;
    std::vector<Vec3>& x = r.restored.vertices;
    // The bound of n_f . l: a hair above 0 (1e-9 mm^2, so that a face held at its bound does
    // not round to grazing-away), or, for a face already not millable at the start, its
    // current value: "do not get worse".
    constexpr double margin = 1e-9;
    std::vector<double> floorOf(nf, 0.0);
    for (std::size_t f = 0; f < nf; ++f) {
        const core::Index* c = &filtered.faceIndices[filtered.faceStart[f]];
        floorOf[f] = std::min(margin, facing(x[c[0]], x[c[1]], x[c[2]], faceElevation[f]));
    }

    std::vector<HalfSpace> cs;
    for (int sweep = 0; sweep < params.iterations; ++sweep) {
        progress.report(static_cast<double>(sweep) / params.iterations, "detail recovery");
        double moved = 0;
        for (std::size_t v = 0; v < nv; ++v) {
            if (neighbours[v].empty()) continue;
            Vec3 mean = Vec3::Zero();
            for (core::Index u : neighbours[v]) mean += x[u];
            const Vec3 target = mean / static_cast<double>(neighbours[v].size()) + delta[v];
            // n_f . l with the face's corners rotated to start at v, (v, b, c):
            // n_f = b x c + (c - b) x v, so n_f . l = (b x c) . l + v . (l x (c - b)) >= floor.
            cs.clear();
            for (std::uint32_t f : incident[v]) {
                const core::Index* c = &filtered.faceIndices[filtered.faceStart[f]];
                const int k = c[0] == v ? 0 : c[1] == v ? 1 : 2;
                const Vec3& b = x[c[(k + 1) % 3]];
                const Vec3& cc = x[c[(k + 2) % 3]];
                const Vec3& l = faceElevation[f];
                cs.push_back({l.cross(cc - b), floorOf[f] - b.cross(cc).dot(l)});
            }
            const Vec3 next = project(cs, target, x[v]);
            moved = std::max(moved, (next - x[v]).norm());
            x[v] = next;
        }
        r.sweeps = sweep + 1;
        if (moved <= params.tolerance) break;
    }
    progress.report(1.0, "detail recovery");

    for (std::size_t f = 0; f < nf; ++f) {
        const core::Index* c = &r.restored.faceIndices[r.restored.faceStart[f]];
        const Vec3 n = (x[c[1]] - x[c[0]]).cross(x[c[2]] - x[c[0]]);
        if (n.dot(faceElevation[f]) < 0) {
            r.nonVisibleFaces.push_back(static_cast<std::uint32_t>(f));
            r.nonVisibleArea += 0.5 * n.norm();
        }
    }
    const double diagonal = std::max(original.bounds().diagonal(), 1e-12);
    for (std::size_t v = 0; v < nv; ++v) {
        const double d = (x[v] - original.vertices[v]).norm() / diagonal;
        const double e = (filtered.vertices[v] - original.vertices[v]).norm() / diagonal;
        r.meanDistance += d;
        r.maxDistance = std::max(r.maxDistance, d);
        r.filteredMeanDistance += e;
        r.filteredMaxDistance = std::max(r.filteredMaxDistance, e);
    }
    if (nv > 0) {
        r.meanDistance /= static_cast<double>(nv);
        r.filteredMeanDistance /= static_cast<double>(nv);
    }
    return r;
}

} // namespace fresa::cam
