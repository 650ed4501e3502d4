// Small closed meshes with known answers, shared by the test suites.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/core/mesh.hpp"

#include <cmath>
#include <numbers>

namespace fresa::test {

/// Axis-aligned box [lo, hi] as 6 outward quads, in the order -X, +X, -Y, +Y, -Z, +Z.
inline core::Mesh boxMesh(const core::Vec3& lo, const core::Vec3& hi)
{
    core::Mesh m;
    for (int i = 0; i < 8; ++i)
        m.addVertex(core::Vec3(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z()));
    m.addQuad(0, 4, 6, 2);  // -X
    m.addQuad(1, 3, 7, 5);  // +X
    m.addQuad(0, 1, 5, 4);  // -Y
    m.addQuad(2, 6, 7, 3);  // +Y
    m.addQuad(0, 2, 3, 1);  // -Z
    m.addQuad(4, 5, 7, 6);  // +Z
    return m;
}

/// Closed cylinder along +Z, z in [0, length], radius r: side triangles first (2 per
/// segment, faces [0, sideEnd)), then the top cap fan [sideEnd, topEnd), then the bottom
/// cap fan [topEnd, faceCount()).
struct Cylinder {
    core::Mesh mesh;
    std::size_t sideEnd = 0, topEnd = 0;
};

inline Cylinder cylinder(double r, double length, int segments)
{
    using core::Index;
    Cylinder c;
    core::Mesh& m = c.mesh;
    for (int i = 0; i < segments; ++i) {
        const double phi = 2 * std::numbers::pi * i / segments;
        m.addVertex(core::Vec3(r * std::cos(phi), r * std::sin(phi), 0.0));
    }
    for (int i = 0; i < segments; ++i) m.addVertex(core::Vec3(m.vertices[i].x(), m.vertices[i].y(), length));
    const Index cb = m.addVertex(core::Vec3(0, 0, 0)), ct = m.addVertex(core::Vec3(0, 0, length));
    auto b = [&](int i) { return static_cast<Index>(i % segments); };
    auto t = [&](int i) { return static_cast<Index>(segments + i % segments); };
    for (int i = 0; i < segments; ++i) {
        m.addTriangle(b(i), b(i + 1), t(i + 1));
        m.addTriangle(b(i), t(i + 1), t(i));
    }
    c.sideEnd = m.faceCount();
    for (int i = 0; i < segments; ++i) m.addTriangle(ct, t(i), t(i + 1));
    c.topEnd = m.faceCount();
    for (int i = 0; i < segments; ++i) m.addTriangle(cb, b(i + 1), b(i));
    return c;
}

/// Whether `p` is inside the closed mesh `m`: parity of the crossings of one skew ray from p
/// (Möller-Trumbore on the faces' fan triangles). A ray through an edge or a vertex can
/// miscount; the skew direction makes that unlikely for the tests' sample points.
inline bool insideByRayParity(const core::Mesh& m, const core::Vec3& p)
{
    const core::Vec3 d = core::Vec3(0.1234, 0.0456, 1.0).normalized();
    int hits = 0;
    for (std::size_t f = 0; f < m.faceCount(); ++f) {
        const auto idx = m.face(f);
        for (std::size_t k = 1; k + 1 < idx.size(); ++k) {
            const core::Vec3 &a = m.vertices[idx[0]], &b = m.vertices[idx[k]], &c = m.vertices[idx[k + 1]];
            const core::Vec3 e1 = b - a, e2 = c - a, h = d.cross(e2);
            const double det = e1.dot(h);
            if (std::abs(det) < 1e-15) continue;
            const core::Vec3 s = p - a;
            const double u = s.dot(h) / det;
            if (u < 0 || u > 1) continue;
            const core::Vec3 q = s.cross(e1);
            const double v = d.dot(q) / det;
            if (v < 0 || u + v > 1) continue;
            if (e2.dot(q) / det > 0) ++hits;
        }
    }
    return hits % 2 == 1;
}

} // namespace fresa::test
