// Fresa — tri-dexel material-removal model of a stock turning on the A axis (issue 5, simulation).
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Why tri-dexel. The verification of a whole 4-axis job (100K+ moves, 0.05 mm detail on a
// 72 mm x 88 mm stock) needs a volumetric model that is both fine and cheap to cut:
//  - a voxel grid at 0.05 mm holds 1760 x 1440 x 1440 = 3.6 G cells (3.6 GB at a byte a
//    cell, and the surface is then only known to a cell);
//  - OpenVDB level sets are compact, but each move is a CSG difference with a rasterised
//    sweep (re-voxelise the tool's swept volume, then rebuild the narrow band): far too
//    slow for 100K+ moves;
//  - a tri-dexel model stores three orthogonal grids of rays (along X, Y and Z of the
//    stock frame, spacing `resolution`), each holding the sorted list of its material
//    intervals: 3 x 2.1-2.5 M rays of 24 bytes (two intervals inline) ~ 170 MB for that
//    stock. A cut is exact along every ray it touches (one closed-form ray/swept-shape
//    interval per ray), so the surface is known to float precision along the rays, and
//    only the rays inside the sweep's bounding box are visited.
//
// Frames (shared with the job generator, fresa/cam/job.hpp):
//  - stock frame: rotation axis along +X, Y = Z = 0 on the axis; a cylinder stock spans
//    x in [0, length];
//  - program positions are work coordinates X Y Z (mm) and A (degrees), Y = Z = 0 on the
//    rotary axis; a stock point p_s appears at Rx(A) p_s (right-handed rotation by A
//    about +X). A tool tip t_w at angle A is at Rx(-A) t_w in the stock frame, and the
//    tool axis (+Z in work coordinates, from the tip up the shank) is Rx(-A) e_z there.
//
// Point classification rule: the three dexels through a point's cell (the nearest ray of
// each grid) each say inside or outside at the point's coordinate along them; the point
// is material when at least two agree that it is (majority vote). Where a query has a
// direction (signedDeviation along a normal), the grid whose axis is closest to that
// direction decides, interpolated bilinearly between its 4 nearest rays: along its own
// axis a dexel is exact, across it it is sampled at `resolution`.
#pragma once

#include "fresa/cam/drop_cutter.hpp"
#include "fresa/core/mesh.hpp"
#include "fresa/core/progress.hpp"
#include "fresa/gcode/interpreter.hpp"

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace fresa::cam {

/// A cutter as the simulation sees it, all in mm. The flutes (cutting part) span heights
/// [0, fluteLength] above the tip along the tool axis; above them the shank (diameter
/// shankDiameter) only collides. Flat: cylinder of radius diameter/2. Ball: hemisphere of
/// radius diameter/2 on a cylinder. Bull: torus corner of radius cornerRadius (in
/// (0, diameter/2)) around a flat bottom disc of radius diameter/2 - cornerRadius.
struct SimCutter {
    CutterShape shape = CutterShape::Ball;
    double diameter = 1.0;       ///< mm, > 0
    double cornerRadius = 0.0;   ///< mm, Bull only, in (0, diameter/2]
    double fluteLength = 3.0;    ///< mm, >= the ball/corner radius
    double shankDiameter = 3.175; ///< mm, > 0 for collisionVolume
};

/// Tri-dexel stock (see the file comment). Copyable; cut() is not thread-safe on one
/// object, const members are. Results are bit-for-bit deterministic whatever the thread
/// count (rays are independent; sums are reduced in a fixed order).
class DexelStock {
public:
    /// Material interval [lo, hi] along a ray, stock-frame coordinate of the ray's axis, mm.
    struct Interval {
        float lo, hi;
    };

    /// Cylinder of `diameter` about +X spanning x in [0, length], all mm; rays every
    /// `resolution` mm. Throws core::UsageError unless diameter, length > 0 and
    /// resolution in (0, min(diameter, length)] with at most 2^31 rays per grid.
    static DexelStock cylinder(double diameter, double length, double resolution);
    /// The inside of a closed mesh given in the stock frame (mm). Each ray's intervals are
    /// the pairs of its sorted crossings with the faces (parity; edges and vertices hit
    /// exactly are counted once by a top-left rule). Throws core::InputError when the mesh
    /// is not closed (boundary or non-manifold edges) or empty, core::UsageError for a bad
    /// resolution (as cylinder()).
    static DexelStock fromMesh(const core::Mesh& closedMesh, double resolution);

    double resolution() const { return h_; }
    /// Grid box (stock frame, mm): the material's initial bounds plus one cell of margin.
    core::BoundingBox bounds() const;

    /// Removes the volume swept by the cutter's flutes from `from` to `to` (work
    /// coordinates X Y Z mm, A degrees; all four interpolated linearly, so A sweeps a
    /// helix in the stock frame). The motion is split into steps whose angle keeps the
    /// sagitta of the farthest flute point within chordTolerance/2 (mm, > 0). Per step,
    /// spheres (ball end; bull corner sampled as spheres on its circle, spaced so that the
    /// scallop between them stays below min(chordTolerance, resolution/4)) sweep exact
    /// capsules between their exact end positions; cylinders translate along the chord
    /// with the mid-step axis (a cylinder swept along a segment is convex: its ray
    /// interval is computed exactly), so at a step's ends they are tilted by half the
    /// step angle about their mid height. The flat disc at the tip (a flat end, a bull's
    /// bottom inside its corner) then has its rim off along the axis by radius x
    /// angle/2: the steps keep that within chordTolerance/4 and the slices' own tilt
    /// within chordTolerance/4, so a flat or bull sweep stays within chordTolerance of
    /// the helical sweep; a ball's cylinder meets the sphere where both are vertical (its
    /// rim's tilt is second order), its slices' tilt stays within chordTolerance/2. Not
    /// bounded: the flute top plane (radius x angle/2; the shank check covers it).
    /// Without A motion the sweep is exact per ray, and the move is one step whatever its
    /// length (the sweep of a segment is one primitive per slice).
    /// Returns the removed volume, mm^3 (interval length removed x cell area, averaged
    /// over the three grids). Throws core::UsageError for a bad cutter or tolerance.
    /// Cost: only the rays under each primitive's footprint are visited (per row, not the
    /// bounding box), bricks of 8 x 8 rays without material in range are skipped, moves
    /// beyond the material's radius about X return at once, and the three grids (each in 4
    /// bands of brick rows) are cut concurrently (the result does not depend on the thread
    /// count). Many small moves: simulate() runs a whole batch that way, far cheaper.
    double cut(const SimCutter& cutter, const gcode::Vec4& from, const gcode::Vec4& to, double chordTolerance = 0.01);
    /// The same in a fixed setup frame (3-axis end setups): work coordinates
    /// p_w = stockToWorkRotation p_s + offset (mm; the rotation orthonormal, det +1), the
    /// tool axis +Z of the work frame (stockToWorkRotation^T e_z in the stock frame), no A.
    /// Every sweep is then exact per ray (spheres, bull corner spheres as above).
    /// Throws core::UsageError for a bad cutter, tolerance or frame.
    double cut(const SimCutter& cutter, const core::Vec3& from, const core::Vec3& to,
               const Eigen::Matrix3d& stockToWorkRotation, const core::Vec3& offset, double chordTolerance = 0.01);

    /// Volume (mm^3) of material that the shank cylinder above the flutes (diameter
    /// cutter.shankDiameter, heights [fluteLength, fluteLength + shankLength] above the
    /// tip) meets while moving from `from` to `to`, without removing anything. The sweep
    /// is the union over the move (no double counting); its chord tolerance is the
    /// resolution. sampleSpacing (mm, >= 0; default 0 = every ray): visit only the rays
    /// whose indices are multiples of k = max(1, floor(sampleSpacing / resolution)) across
    /// each grid, each standing for k x k rays (k^2 times cheaper; contacts narrower than
    /// k x resolution may be missed: for crash checks, not for volumes).
    /// Throws core::UsageError for a bad cutter, shankLength <= 0 or sampleSpacing < 0.
    double collisionVolume(const SimCutter& cutter, double shankLength, const gcode::Vec4& from,
                           const gcode::Vec4& to, double sampleSpacing = 0.0) const;
    /// The same in a fixed setup frame (see the fixed-frame cut()).
    double collisionVolume(const SimCutter& cutter, double shankLength, const core::Vec3& from, const core::Vec3& to,
                           const Eigen::Matrix3d& stockToWorkRotation, const core::Vec3& offset,
                           double sampleSpacing = 0.0) const;

    /// One move of a simulate() batch: the cut of cut() (A axis, or the fixed setup frame
    /// when fixedFrame; then from/to.a are ignored), then up to two collisionVolume()
    /// checks measured right after that cut (shank, holder).
    struct SimMove {
        struct Contact {
            SimCutter part;             ///< its fluteLength is where the checked cylinder starts, mm
            double length = 0.0;        ///< mm, > 0: the checked cylinder's length
            double sampleSpacing = 0.0; ///< mm, >= 0 (collisionVolume())
        };
        const SimCutter* cutter = nullptr;  ///< non-null, outlives the call
        gcode::Vec4 from{}, to{};           ///< work coordinates, mm and degrees
        bool fixedFrame = false;
        Eigen::Matrix3d stockToWorkRotation = Eigen::Matrix3d::Identity();  ///< fixedFrame only
        core::Vec3 offset = core::Vec3::Zero();                              ///< fixedFrame only, mm
        double chordTolerance = 0.01;       ///< mm, > 0
        std::array<Contact, 2> contacts{};
        int contactCount = 0;               ///< 0..2
    };
    /// What simulate() measured for one move: removed volume (cut()) and each contact's
    /// volume (collisionVolume()), mm^3.
    struct SimOutcome {
        double removed = 0.0;
        std::array<double, 2> contact{0.0, 0.0};
    };
    /// Runs the moves in order: bit for bit the same state and figures as calling cut()
    /// then each contact's collisionVolume() move by move, but the grids (and bands of
    /// brick rows within them) run as independent streams over the whole batch, in
    /// parallel, which keeps both cores busy on the many small finishing moves. Every move
    /// is validated (the errors of cut() and collisionVolume()) before anything is cut.
    std::vector<SimOutcome> simulate(const std::vector<SimMove>& moves);

    /// Majority vote of the three dexels through the point's cell (file comment).
    bool isMaterial(const core::Vec3& stockPoint) const;
    /// Signed distance-like field of grid `axis` (0 X, 1 Y, 2 Z) at p, mm: bilinear blend
    /// over the 4 nearest rays of each ray's distance along it to its nearest interval end
    /// (> 0 inside material, < 0 outside), clamped to +-clamp. Exact for planes.
    double axisField(int axis, const core::Vec3& p, double clamp) const;

    double volume() const;  ///< mm^3, averaged over the three grids
    std::size_t memoryBytes() const;  ///< bytes held by the rays and their interval storage
    std::size_t intervalCount() const;  ///< all intervals of the three grids

    /// Closed, consistently oriented (outward) triangle mesh of the material, stock frame,
    /// mm. Marching tetrahedra (each cube split into 6 around its main diagonal, which
    /// needs no case table and is never ambiguous) on nodes placed on the X rays every
    /// `cellSize` (rounded to a multiple of the resolution, >= resolution): node state is
    /// the X dexel's, crossings on axis-aligned edges are the exact dexel ends where the
    /// dexel along that edge has one, others interpolate a distance estimate.
    /// Throws core::UsageError for cellSize < resolution; cancellable.
    core::Mesh mesh(double cellSize, core::Progress& progress) const;

    /// Intervals of one ray, for tests and tools: grid `axis` (0 X, 1 Y, 2 Z), ray
    /// (i1, i2) indexing the two other axes in cyclic order (X: Y, Z; Y: Z, X; Z: X, Y).
    std::vector<Interval> rayIntervals(int axis, int i1, int i2) const;
    std::array<int, 3> gridSize() const { return {n_[0], n_[1], n_[2]}; }  ///< cells per axis

    /// Small vector of intervals: two inline, more on the heap. 24 bytes.
    class IntervalList {
    public:
        IntervalList() = default;
        IntervalList(const IntervalList& o);
        IntervalList(IntervalList&& o) noexcept;
        IntervalList& operator=(const IntervalList& o);
        IntervalList& operator=(IntervalList&& o) noexcept;
        ~IntervalList();

        std::uint32_t size() const { return size_; }
        const Interval* data() const { return cap_ > kInline ? heap_ : local_; }
        const Interval* begin() const { return data(); }
        const Interval* end() const { return data() + size_; }
        void assign(const Interval* src, std::uint32_t n);
        std::size_t heapBytes() const { return cap_ > kInline ? cap_ * sizeof(Interval) : 0; }

    private:
        static constexpr std::uint32_t kInline = 2;
        std::uint32_t size_ = 0, cap_ = kInline;
        union {
            Interval local_[kInline];
            Interval* heap_;
        };
    };

private:
    DexelStock() = default;
    void init(const core::BoundingBox& box, double resolution);
    const IntervalList& ray(int axis, int i1, int i2) const;

    friend struct DexelAccess;

    double h_ = 0.0;
    core::Vec3 origin_ = core::Vec3::Zero();  ///< grid min corner; ray (i1, i2) at origin + (i + 0.5) h
    std::array<int, 3> n_{0, 0, 0};
    std::array<std::vector<IntervalList>, 3> rays_;
    /// Upper bound of the material's distance from the X axis, mm (cuts only shrink it).
    double materialRadius_ = std::numeric_limits<double>::infinity();
    /// Occupancy of 8 x 8 bricks of rays per grid: bit k set when a ray of the brick may
    /// hold material in the k-th of 64 equal segments of the grid's length. Always a
    /// superset of the material (cuts only remove); cut() tightens the bricks it changed
    /// (dirty) the next time it visits them, and skips the bricks whose bits miss a
    /// primitive's range without reading their rays.
    std::array<std::vector<std::uint64_t>, 3> brickBits_;
    std::array<std::vector<std::uint8_t>, 3> brickDirty_;
    /// Per ray: its own segment bits (brickBits_ is their OR over the brick), valid when
    /// rayStale_ is 0. A cut marks the rays it changed stale, so refreshing a dirty brick
    /// recomputes only those rays instead of all 64.
    std::array<std::vector<std::uint64_t>, 3> rayBits_;
    std::array<std::vector<std::uint8_t>, 3> rayStale_;
    std::array<int, 3> bricksAcross_{0, 0, 0};  ///< bricks along the first cross axis, per grid
};

/// Signed deviation of each vertex of `model` (stock frame, mm) from the simulated
/// surface, measured along the vertex normal (area-weighted face normals, outward):
/// > 0 leftover material outside the model surface, < 0 gouge (material removed inside
/// the model). Searches up to maxDistance (mm, > 0) each way and clamps to +-maxDistance
/// when no crossing is found. Uses axisField() of the grid closest to the normal; planes
/// are exact, curved surfaces within O(resolution^2 x curvature). Parallel, deterministic.
std::vector<double> signedDeviation(const DexelStock& stock, const core::Mesh& model, double maxDistance,
                                    core::Progress& progress);

} // namespace fresa::cam
