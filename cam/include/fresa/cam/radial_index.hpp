// Fresa — a drop-cutter index for queries on the line y = 0 over turned triangles (rotary finishing, per angle).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The continuous rotary finishing (rotary.hpp) drops the cutter, axis +Z, at (x, 0) onto
// the part turned by A: every query of one angle lies on the line y = 0 of the turned
// frame. A 2-D drop-cutter grid (DropCutter) per angle spends more time being built than
// being queried; this index keeps the triangles that can meet a cutter of radius <= reach
// standing over that line (|y| of their box within reach), buckets them along X by their
// X extent, and answers a query by scanning the buckets within the cutter's radius, each
// sorted by its triangles' top Z with the same early stop as DropCutter.
//
// Same answers as DropCutter, bit for bit: each triangle's packed record (vertices, unit
// normal, plane offset, box) is computed from the turned vertices with the same operations
// as DropCutter's constructor (the box and top when the index is built, the rest when a
// query first tests the triangle: most are never tested), and each candidate is tested with the same per-triangle
// contact (facet, edges, vertices) and the same box test, so the maximum is the same
// number. (Both indexes prune a triangle's edges against the best height found so far; a
// different visiting order could only matter where two contact heights computed along
// different routes differ in the last bit at the very same point, which the tests' random
// positions and the kitten job never produce.)
//
// Units: millimetres. Angles enter as the cosine and sine of the turn (the caller's own
// rounding of the angle is kept: RadialDrop passes cos and sin of 2 pi j / N radians).
#pragma once

#include "fresa/cam/drop_cutter.hpp"
#include "fresa/core/mesh.hpp"

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace fresa::cam {

/// The three corners of a triangle (mm), packed for the line index.
struct TriangleCorners {
    core::Vec3 a, b, c;
};

/// Drop-cutter index for cutters centred on the line y = 0 (X varies), over some triangles
/// turned about +X. Deterministic (each answer depends on nothing but the position). Not
/// thread-safe: a triangle's full record (normal, plane) is computed on its first test and
/// kept, so one index serves one thread (RadialDrop builds one per angle and worker);
/// move-only. The triangles given to the constructor must outlive the index.
class LineDropCutter {
public:
    /// `triangles`: mm, any frame with the rotary axis along +X. `members`: the indices of
    /// the triangles to index (any order). Each is turned about +X by the angle whose
    /// cosine is `cosA` and sine `sinA`: (x, y, z) -> (x, c y - s z, s y + c z). `reach`
    /// (mm, > 0): the largest cutter radius that will be dropped; triangles whose box is
    /// farther than that from the line are left out. `xs` (mm, optional, ascending): the
    /// only X positions that will be queried; when given, triangles farther than reach from
    /// all of them along X are left out too (no answer changes), and a query elsewhere
    /// throws. Throws core::InputError for a member out of range, core::UsageError for
    /// reach <= 0 or non-finite, or xs not finite and ascending. An empty member list is
    /// allowed (every drop returns the floor).
    LineDropCutter(std::span<const TriangleCorners> triangles, std::span<const std::uint32_t> members, double cosA,
                   double sinA, double reach, std::span<const double> xs = {});
    ~LineDropCutter();
    LineDropCutter(LineDropCutter&&) noexcept;
    LineDropCutter& operator=(LineDropCutter&&) noexcept;
    LineDropCutter(const LineDropCutter&) = delete;
    LineDropCutter& operator=(const LineDropCutter&) = delete;

    /// Tool-tip Z (mm, turned frame) of the cutter centred at (x, 0) coming down from
    /// +infinity: max(floor, contact), exactly DropCutter(turned members).drop(cutter, x, 0,
    /// floor). Throws core::UsageError for an invalid cutter (validateCutter), a cutter
    /// radius above reach, a non-finite x, or an x not within 1e-9 mm of one of `xs` (when
    /// given). floor may be -infinity.
    double drop(const Cutter& cutter, double x, double floor);

    /// Triangles kept (members near the line and, with `xs`, near a queried X).
    std::size_t triangleCount() const;
    double reach() const noexcept { return reach_; }

    struct Index;  ///< implementation detail (radial_index.cpp)

private:
    std::unique_ptr<Index> index_;
    std::vector<double> xs_;
    double reach_ = 0;
};

} // namespace fresa::cam
