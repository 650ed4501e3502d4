// Fresa — exact drop-cutter of flat, ball and bull cutters onto a triangle mesh, and scallop stepovers.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The drop-cutter is the core query of 3-axis finishing rasters and of roughing floors
// (issue 4, "Toolpaths"; the seed's own toolpaths came from Fusion 360, thesis A.4.1):
// a cutter with its axis along +Z, centred at (x, y), comes down from +infinity until
// it first touches the mesh; the answer is the height of its tip (lowest point).
//
// The cutter shape is exact. With R = diameter/2, r = cornerRadius, a = R - r, the
// cutter's lower surface at radial distance rho <= R from the axis lies at
// tip + f(rho):
//   flat (r = 0)  : f = 0                                 (a flat disc of radius R),
//   ball (r = R)  : f = R - sqrt(R^2 - rho^2)              (a sphere),
//   bull (0<r<R)  : f = 0 for rho <= a, else r - sqrt(r^2 - (rho - a)^2)  (a torus),
// and the cutter is a solid of revolution above it (the shank's cylinder goes up to
// infinity, so a point with rho <= R is touched from above). The drop height is
// max over mesh points q within the disc of q.z - f(rho(q)). Because f(|q - c|) is convex
// in q, the height over one triangle is a concave function: its maximum is the facet
// contact when that lies inside the triangle, else the best of the three edge contacts;
// every candidate is the height of a real contact point, so nothing is over- or
// under-estimated beyond rounding (see DropCutter::drop for the accuracy per shape).
//
// Units: millimetres throughout.
#pragma once

#include "fresa/core/mesh.hpp"
#include "fresa/core/progress.hpp"

#include <Eigen/Core>

#include <cstddef>
#include <limits>
#include <memory>
#include <span>
#include <vector>

namespace fresa::cam {

enum class CutterShape { Flat, Ball, Bull };

/// A cutter, axis along +Z, tip = lowest point. mm.
struct Cutter {
    CutterShape shape = CutterShape::Ball;
    double diameter = 1.0;      ///< mm, > 0
    double cornerRadius = 0.5;  ///< mm. Flat: 0; Ball: diameter/2; Bull: 0 < r < diameter/2
};

/// Throws core::UsageError naming the fault: a non-finite value, diameter <= 0, or a
/// corner radius inconsistent with the shape (flat: must be 0; ball: must equal
/// diameter/2 within 1e-12 relative; bull: must lie strictly between 0 and diameter/2).
void validateCutter(const Cutter& cutter);

/// Flat end mill of the given diameter (mm, > 0; checked by validateCutter).
Cutter flatCutter(double diameter);
/// Ball end mill of the given diameter (mm, > 0); cornerRadius = diameter/2.
Cutter ballCutter(double diameter);
/// Bull-nose (torus) end mill: diameter mm, 0 < cornerRadius < diameter/2 mm.
Cutter bullCutter(double diameter, double cornerRadius);

/// An immutable spatial index over a mesh for drop-cutter queries. Queries are const,
/// thread-safe and deterministic (each point's answer depends on nothing else, whatever
/// the thread count). Cheap to copy (the index is shared).
///
/// Index: a uniform grid over the triangles' XY bounding boxes; each cell lists its
/// triangles sorted by their top Z (descending). A query visits the cells overlapping the
/// cutter's XY disc, centre cell first, and stops in each cell at the first triangle
/// whose top is not above the best height found (the tip never rises above the highest
/// point it touches). Triangles whose box covers many cells sit in one shared list.
class DropCutter {
public:
    /// Builds the index over `mesh` (any polygon faces, fan-triangulated; mm). Copies
    /// what it needs (the mesh may die). Throws core::InputError when the mesh is invalid
    /// (core::Mesh::validate: non-finite coordinates, bad indices). An empty mesh is
    /// allowed (every drop returns the floor).
    explicit DropCutter(const core::Mesh& mesh);

    /// Tool-tip Z (mm) when the cutter, axis along Z, centred at (x, y) mm, comes down
    /// from +infinity until it first touches the mesh; returns max(floor, contact), i.e.
    /// `floor` when it touches nothing or the contact is lower. Throws core::UsageError
    /// for an invalid cutter (validateCutter) or non-finite x, y; floor may be -infinity.
    /// Accuracy: flat and ball are closed-form (rounding only, ~1e-12 mm on a 100 mm
    /// part); the bull's edge contact (torus vs line, a quartic) is found by bisection on
    /// the derivative of the concave contact height along the edge, stopped when the
    /// tangent-line upper bound is within 1e-12 mm of the best value seen.
    double drop(const Cutter& cutter, double x, double y, double floor) const;

    /// Batch: out[i] = drop(cutter, xy[i].x(), xy[i].y(), floor). TBB-parallel, results
    /// bit-identical to the serial call. Throws core::InputError when out.size() !=
    /// xy.size(). Calls progress->report(fraction, "drop-cutter") between blocks when
    /// given (a cancel then throws core::Cancelled).
    void drop(const Cutter& cutter, std::span<const Eigen::Vector2d> xy, double floor, std::span<double> out,
              core::Progress* progress = nullptr) const;

    /// Grid: the drop at (x0 + i*step, y0 + j*step) stored at [j*nx + i], i < nx, j < ny.
    /// Preconditions (else core::UsageError): nx, ny >= 1, step > 0 finite, x0, y0 finite.
    std::vector<double> dropGrid(const Cutter& cutter, double x0, double y0, double step, int nx, int ny,
                                 double floor, core::Progress* progress = nullptr) const;

    /// Reference: the same per-triangle contact over every triangle, without the index
    /// or any pruning (O(#triangles) per call). For tests and benchmarks; same contract
    /// as drop().
    double dropBruteForce(const Cutter& cutter, double x, double y, double floor) const;

    /// Number of (fan) triangles indexed.
    std::size_t triangleCount() const;
    /// Bounding box of the mesh's vertices (mm); invalid() for an empty mesh.
    const core::BoundingBox& bounds() const;

    struct Index;  ///< implementation detail (drop_cutter.cpp)

private:
    std::shared_ptr<const Index> index_;
    core::BoundingBox bounds_;
};

/// Raster stepover (mm): the distance between adjacent parallel passes, measured between
/// the cutter-location passes (the horizontal distance between the cutter axes), that
/// leaves a scallop of height `scallop` (mm, > 0) with this cutter.
///
/// Flat surface (surfaceRadius = +infinity): ball 2 sqrt(2 R h - h^2); bull
/// (D - 2r) + 2 sqrt(2 r h - h^2); flat D (its bottom leaves no scallop).
///
/// Curved surface (the cross-section normal to the raster is a circle of radius
/// surfaceRadius mm: > 0 convex, < 0 concave with |surfaceRadius| > R): the two passes
/// lie symmetrically about the point where the surface normal is the cutter axis (the
/// top of a convex surface, the bottom of a concave one), each dropped onto the circle
/// exactly; the scallop is the height above the surface of the cusp midway, where the
/// adjacent cutter profiles meet (for a ball: circle-circle geometry, the profile
/// centres on the offset circle of radius |Rs| +- R). The height of that cusp is a
/// closed form in the half-stepover and increases with it; the stepover is found by
/// bisection to ~1e-15 relative. A convex surface: the ball and bull's cusp is between
/// their corner circles (bull: (D - 2r) plus the ball-of-radius-r chord); a flat's
/// bottom bridges the top, so it returns D. A concave surface: the cutter touches with
/// its outer corner (a flat with its corner edge) and cannot reach the bottom, so the
/// scallop cannot be smaller than the one a single pass leaves.
///
/// Returns the largest stepover, at most D (or at most 2(|Rs| - R) in a concave surface
/// tighter than 2R), whose scallop is <= `scallop`. Throws core::UsageError for an
/// invalid cutter, a non-finite or non-positive scallop, a scallop the cutter cannot
/// reach (concave), surfaceRadius == 0, NaN, or concave with |surfaceRadius| <= R.
double scallopStepover(const Cutter& cutter, double scallop,
                       double surfaceRadius = std::numeric_limits<double>::infinity());

} // namespace fresa::cam
