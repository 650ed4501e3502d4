// Fresa — SkinMixer's signed, select-value and blended fields and the blend isosurface (seed 4.2.3).
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The second translation unit with OpenVDB (after distance_field.cpp): the voxel loops of the
// blending need the grids themselves, so they cannot sit behind SignedDistanceField's pimpl.
#include "fresa/composer/blend_field.hpp"

#include "fresa/composer/distance_field.hpp"
#include "fresa/core/error.hpp"

#include <openvdb/openvdb.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/VolumeToMesh.h>
#include <openvdb/tree/LeafManager.h>
#include <openvdb/util/NullInterrupter.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>
#include <queue>
#include <string>
#include <utility>

namespace fresa::composer {

namespace {

constexpr double kGiB = 1024.0 * 1024.0 * 1024.0;
/// An isosurface vertex within this many voxels of its origin polygon lies on it (two
/// marching-cubes passes, the re-extraction and F's, put the isosurface within about half a
/// voxel of the faces it follows).
constexpr double kOnFaceVoxels = 1.0;

std::once_flag vdbInitOnce;

class ProgressInterrupter final : public openvdb::util::NullInterrupter {
public:
    explicit ProgressInterrupter(core::Progress& progress) : progress_(progress) {}
    bool wasInterrupted(int /*percent*/ = -1) override { return progress_.cancelled(); }

private:
    core::Progress& progress_;
};

/// OpenVDB mesh adapter over double index-space points and quad/triangle polygons.
struct IndexSpaceMesh {
    const std::vector<openvdb::Vec3d>& points;
    const std::vector<openvdb::Vec4I>& polygons;
    std::size_t polygonCount() const { return polygons.size(); }
    std::size_t pointCount() const { return points.size(); }
    std::size_t vertexCount(std::size_t n) const { return polygons[n][3] == openvdb::util::INVALID_IDX ? 3 : 4; }
    void getIndexSpacePoint(std::size_t n, std::size_t v, openvdb::Vec3d& pos) const
    {
        pos = points[polygons[n][int(v)]];
    }
};

std::string inputLabel(std::size_t i, std::size_t count)
{
    if (count == 1) return "blend field input";
    return i == 0 ? "blend field input 1 (receiver)" : "blend field input 2 (donor)";
}

/// Closest point of triangle (a, b, c) to p as barycentric coordinates (Ericson, Real-Time
/// Collision Detection 5.1.5, region tests).
Eigen::Vector3d closestOnTriangle(const core::Vec3& p, const core::Vec3& a, const core::Vec3& b, const core::Vec3& c)
{
    const core::Vec3 ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
    const core::Vec3 bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) {
        const double v = d1 / (d1 - d3);
        return {1 - v, v, 0};
    }
    const core::Vec3 cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) {
        const double w = d2 / (d2 - d6);
        return {1 - w, 0, w};
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return {0, 1 - w, w};
    }
    const double denom = va + vb + vc;
    if (!(denom > 0)) {  // degenerate triangle: the nearest corner
        const double da = (p - a).squaredNorm(), db = (p - b).squaredNorm(), dc = (p - c).squaredNorm();
        if (da <= db && da <= dc) return {1, 0, 0};
        return db <= dc ? Eigen::Vector3d(0, 1, 0) : Eigen::Vector3d(0, 0, 1);
    }
    const double v = vb / denom, w = vc / denom;
    return {1 - v - w, v, w};
}

void checkInput(const BlendInput& in, const std::string& label)
{
    in.mesh.validate(label);
    if (in.select.size() != in.mesh.vertexCount())
        throw core::InputError(label + ": " + std::to_string(in.select.size()) + " select values for " +
                               std::to_string(in.mesh.vertexCount()) + " vertices");
    if (in.faceClass.size() != in.mesh.faceCount())
        throw core::InputError(label + ": " + std::to_string(in.faceClass.size()) + " face classes for " +
                               std::to_string(in.mesh.faceCount()) + " faces");
    for (std::size_t v = 0; v < in.select.size(); ++v)
        if (!(in.select[v] >= 0.0 && in.select[v] <= 1.0))
            throw core::InputError(label + ": select value of vertex " + std::to_string(v) + " is not in [0, 1]");
}

core::Mesh fromVdb(const std::vector<openvdb::Vec3s>& points, const std::vector<openvdb::Vec3I>& triangles,
                   const std::vector<openvdb::Vec4I>& quads)
{
    core::Mesh mesh;
    mesh.reserve(points.size(), triangles.size() + quads.size(), 4);
    for (const auto& p : points) mesh.addVertex(core::Vec3(p.x(), p.y(), p.z()));
    // volumeToMesh winds clockwise seen from outside; Fresa's meshes are counter-clockwise.
    for (const auto& q : quads) mesh.addQuad(q[3], q[2], q[1], q[0]);
    for (const auto& t : triangles) mesh.addTriangle(t[2], t[1], t[0]);
    return mesh;
}

/// F where both select values are >= t: the inputs' preserved regions overlap in space, as
/// when a donor's cut sits beside the receiver's ring of preserved shoulder faces, whose
/// S = 1 reaches the whole band around them. Eq. 4.4 (the seed's rule here) gives the plain
/// average, whose zero set runs between the two surfaces and misses the donor's preserved
/// border by several voxels, so the stitching (4.2.4) finds no loop along it. The seed's
/// intent for S close to 1 (eqs. 4.5/4.6: "as closest as possible to the original meshes")
/// is kept for both inputs by Shepard weights W_i = S_i / d_i^2, d_i the distance to input
/// i's closest field face: F = F_i on input i's own faces, eq. 4.4's select-weighted mean
/// where both are equally far.
double overlapBlend(double F1, double F2, double S1, double S2, double d1, double d2)
{
    const double a = S1 * d2 * d2, b = S2 * d1 * d1;  // W1, W2 times d1^2 d2^2
    if (!(a + b > 0.0)) return d1 <= d2 ? F1 : F2;
    return (a * F1 + b * F2) / (a + b);
}

} // namespace

const core::ParamTable<BlendFieldParams>& blendFieldParamTable()
{
    static const core::ParamTable<BlendFieldParams> table{
        {"voxel-size", &BlendFieldParams::voxelSize, "mm", 0.0, 1e6,
         "voxel edge of the blending fields; 0: voxel-factor x the smallest average edge length (seed 4.2.7)"},
        {"voxel-factor", &BlendFieldParams::voxelFactor, "", 0.05, 10.0,
         "automatic voxel size as a multiple of the smallest average edge length (seed 4.2.7: 0.7)"},
        {"ring-voxels", &BlendFieldParams::ringVoxels, "", 0.0, 1000.0,
         "radius of the ring of preserved faces added to the field faces, in voxels (seed 4.2.3: 15)"},
        {"band-voxels", &BlendFieldParams::bandVoxels, "", 0.0, 10000.0,
         "band half width of the fields in voxels (>= 1); 0: half the part's cross-section plus 2"},
        {"blend-threshold", &BlendFieldParams::threshold, "", 0.5, 1.0,
         "t of eqs. 4.5-4.7: where one select value is >= t that input's field is kept (seed: 0.99)"},
        {"adaptivity", &BlendFieldParams::adaptivity, "", 0.0, 1.0,
         "isosurface adaptivity (0: one polygon per voxel crossing)"},
        {"field-memory-limit", &BlendFieldParams::memoryLimitGiB, "GiB", 1e-6, 1024.0,
         "refuse blending fields whose estimated peak memory exceeds this"},
        {"union", &BlendFieldParams::unionMode, "replace: union of the two fields (min) instead of blending (seed 4.4.2)"}};
    return table;
}

double averageEdgeLength(const core::Mesh& mesh)
{
    double sum = 0.0;
    std::size_t n = 0;
    for (std::size_t f = 0; f < mesh.faceCount(); ++f) {
        const auto idx = mesh.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            sum += (mesh.vertices[idx[k]] - mesh.vertices[idx[(k + 1) % idx.size()]]).norm();
            ++n;
        }
    }
    return n ? sum / double(n) : 0.0;
}

std::vector<core::Index> fieldFaces(const BlendInput& input, Operation operation, double ringRadius)
{
    checkInput(input, "field faces input");
    const core::Mesh& m = input.mesh;
    const std::size_t F = m.faceCount(), V = m.vertexCount();
    std::vector<std::uint8_t> chosen(F, 0);
    for (std::size_t f = 0; f < F; ++f) {
        if (operation == Operation::Replace) {
            chosen[f] = input.faceClass[f] == FaceClass::Blended;
        } else if (input.faceClass[f] != FaceClass::Discarded) {
            for (core::Index v : m.face(f))
                if (input.select[v] > 0.5 && input.select[v] < 1.0) chosen[f] = 1;
        }
    }
    // Border vertices of the preserved set: on a preserved face and on a face that is not.
    std::vector<std::uint8_t> onPreserved(V, 0), onOther(V, 0);
    for (std::size_t f = 0; f < F; ++f)
        for (core::Index v : m.face(f)) (input.faceClass[f] == FaceClass::Preserved ? onPreserved : onOther)[v] = 1;
    // Dijkstra from them along the preserved faces' edges, up to ringRadius.
    std::vector<std::vector<std::pair<core::Index, double>>> edges(V);
    for (std::size_t f = 0; f < F; ++f) {
        if (input.faceClass[f] != FaceClass::Preserved) continue;
        const auto idx = m.face(f);
        for (std::size_t k = 0; k < idx.size(); ++k) {
            const core::Index a = idx[k], b = idx[(k + 1) % idx.size()];
            const double len = (m.vertices[a] - m.vertices[b]).norm();
            edges[a].emplace_back(b, len);
            edges[b].emplace_back(a, len);
        }
    }
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> dist(V, inf);
    using Item = std::pair<double, core::Index>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    for (std::size_t v = 0; v < V; ++v)
        if (onPreserved[v] && onOther[v]) {
            dist[v] = 0.0;
            queue.emplace(0.0, static_cast<core::Index>(v));
        }
    while (!queue.empty()) {
        const auto [d, v] = queue.top();
        queue.pop();
        if (d > dist[v]) continue;
        for (const auto& [w, len] : edges[v]) {
            const double nd = d + len;
            if (nd < dist[w] && nd < ringRadius) {
                dist[w] = nd;
                queue.emplace(nd, w);
            }
        }
    }
    std::vector<core::Index> out;
    for (std::size_t f = 0; f < F; ++f) {
        bool take = chosen[f];
        if (!take && input.faceClass[f] == FaceClass::Preserved)
            for (core::Index v : m.face(f)) take = take || dist[v] < ringRadius;
        if (take) out.push_back(static_cast<core::Index>(f));
    }
    return out;
}

double polygonWeights(const core::Mesh& mesh, std::size_t face, const core::Vec3& p, std::vector<double>& weights,
                      core::Vec3* closest)
{
    const auto idx = mesh.face(face);
    const std::size_t n = idx.size();
    weights.assign(n, 0.0);
    if (n == 3) {
        const core::Vec3 &a = mesh.vertices[idx[0]], &b = mesh.vertices[idx[1]], &c = mesh.vertices[idx[2]];
        const Eigen::Vector3d bc = closestOnTriangle(p, a, b, c);
        for (int k = 0; k < 3; ++k) weights[k] = bc[k];
        const core::Vec3 q = bc[0] * a + bc[1] * b + bc[2] * c;
        if (closest) *closest = q;
        return (p - q).norm();
    }
    // Fig. 4.15c: split about the barycentre.
    core::Vec3 centre = core::Vec3::Zero();
    for (core::Index v : idx) centre += mesh.vertices[v];
    centre /= double(n);
    double best = std::numeric_limits<double>::infinity();
    std::size_t bestK = 0;
    Eigen::Vector3d bestBc(1, 0, 0);
    core::Vec3 bestQ = centre;
    for (std::size_t k = 0; k < n; ++k) {
        const core::Vec3 &a = mesh.vertices[idx[k]], &b = mesh.vertices[idx[(k + 1) % n]];
        const Eigen::Vector3d bc = closestOnTriangle(p, centre, a, b);
        const core::Vec3 q = bc[0] * centre + bc[1] * a + bc[2] * b;
        const double d = (p - q).squaredNorm();
        if (d < best) {
            best = d;
            bestK = k;
            bestBc = bc;
            bestQ = q;
        }
    }
    for (std::size_t k = 0; k < n; ++k) weights[k] = bestBc[0] / double(n);
    weights[bestK] += bestBc[1];
    weights[(bestK + 1) % n] += bestBc[2];
    if (closest) *closest = bestQ;
    return std::sqrt(best);
}

struct BlendField::Impl {
    std::vector<BlendInput> inputs;
    Operation operation = Operation::Remove;
    BlendFieldParams params;
    double voxel = 0.0, band = 0.0;
    std::vector<std::vector<core::Index>> faces;     ///< field faces per input
    std::vector<std::vector<core::Index>> polyFace;  ///< OpenVDB polygon -> mesh face, per input
    std::vector<openvdb::Int32Grid::Ptr> index;      ///< closest polygon, per input
    openvdb::FloatGrid::Ptr field;                   ///< F
    openvdb::math::Transform::Ptr xform;
    FieldStatistics stats;

    /// Closest field face of input i among the index values around index-space point x.
    FieldOrigin originAt(std::size_t i, const openvdb::Vec3d& x, const core::Vec3& p,
                         openvdb::Int32Grid::ConstAccessor& acc, std::vector<double>& w) const
    {
        FieldOrigin o;
        const openvdb::Coord base(int(std::floor(x[0])), int(std::floor(x[1])), int(std::floor(x[2])));
        double best = std::numeric_limits<double>::infinity();
        for (int c = 0; c < 8; ++c) {
            const openvdb::Coord ijk = base.offsetBy(c & 1, (c >> 1) & 1, (c >> 2) & 1);
            openvdb::Int32 poly = 0;
            if (!acc.probeValue(ijk, poly) || poly < 0 || std::size_t(poly) >= polyFace[i].size()) continue;
            const std::int32_t f = static_cast<std::int32_t>(polyFace[i][poly]);
            if (f == o.face) continue;
            const double d = polygonWeights(inputs[i].mesh, std::size_t(f), p, w);
            if (d < best || (d == best && f < o.face)) {
                best = d;
                o.face = f;
            }
        }
        if (o.face >= 0) {
            o.distance = polygonWeights(inputs[i].mesh, std::size_t(o.face), p, w);
            const auto idx = inputs[i].mesh.face(std::size_t(o.face));
            double s = 0.0;
            for (std::size_t k = 0; k < idx.size(); ++k) s += w[k] * inputs[i].select[idx[k]];
            o.select = std::clamp(s, 0.0, 1.0);
        }
        return o;
    }
};

BlendField::BlendField(std::vector<BlendInput> inputs, Operation operation, const BlendFieldParams& params,
                       core::Progress& progress)
    : impl_(std::make_unique<Impl>())
{
    blendFieldParamTable().validate(params, "blend field");
    if (params.bandVoxels != 0.0 && params.bandVoxels < 1.0)
        throw core::UsageError("blend field parameter band-voxels = " + core::formatNumber(params.bandVoxels) +
                               " must be 0 (automatic) or at least 1");
    const std::size_t count = inputs.size();
    if (operation == Operation::Replace ? count != 2 : count != 1)
        throw core::UsageError(std::string("blend field: a ") + operationName(operation) + " takes " +
                               (operation == Operation::Replace ? "2 inputs" : "1 input") + ", got " +
                               std::to_string(count));
    for (std::size_t i = 0; i < count; ++i) checkInput(inputs[i], inputLabel(i, count));
    progress.report(0.0, "field faces");

    Impl& im = *impl_;
    im.operation = operation;
    im.params = params;
    im.inputs = std::move(inputs);

    // Voxel size (seed 4.2.7).
    double voxel = params.voxelSize;
    if (voxel == 0.0) {
        double minEdge = std::numeric_limits<double>::infinity();
        for (const auto& in : im.inputs) {
            const double e = averageEdgeLength(in.mesh);
            if (e > 0) minEdge = std::min(minEdge, e);
        }
        if (!std::isfinite(minEdge))
            throw core::InputError("blend field: the inputs have no edges of positive length to size the voxels by");
        voxel = params.voxelFactor * minEdge;
    }
    im.voxel = voxel;
    im.xform = openvdb::math::Transform::createLinearTransform(voxel);

    // Field faces and the band.
    double band = params.bandVoxels;
    double estimate = 0.0;
    std::vector<core::Mesh> parts(count);
    im.faces.resize(count);
    for (std::size_t i = 0; i < count; ++i) {
        im.faces[i] = fieldFaces(im.inputs[i], operation, params.ringVoxels * voxel);
        if (im.faces[i].empty())
            throw core::InputError(inputLabel(i, count) +
                                   ": no faces between preserved and discarded, nothing to blend (is the "
                                   "operation's joint at the end of the skinned region?)");
        const core::Mesh& m = im.inputs[i].mesh;
        core::Mesh& part = parts[i];  // the field faces alone, for area and bounds
        part.vertices = m.vertices;
        for (core::Index f : im.faces[i]) part.addFace(m.face(f));
        im.stats.fieldFaces[i] = im.faces[i].size();
    }
    if (band == 0.0) {
        for (std::size_t i = 0; i < count; ++i) {
            core::BoundingBox box;
            for (core::Index v : parts[i].faceIndices) box.extend(parts[i].vertices[v]);
            Eigen::Vector3d ext = box.size();
            std::sort(ext.data(), ext.data() + 3);
            band = std::max(band, std::ceil(0.5 * ext[1] / voxel) + 2.0);
        }
        band = std::max(band, 3.0);
    }
    im.band = band;
    for (std::size_t i = 0; i < count; ++i) {
        core::BoundingBox box;
        for (core::Index v : parts[i].faceIndices) box.extend(parts[i].vertices[v]);
        // Each input holds an unsigned float grid with its Int32 index grid, then the closed
        // re-extraction's level set: about twice one level-set build.
        estimate += 2.0 * estimateFieldBytes(parts[i].surfaceArea(), box, voxel, band);
    }
    im.stats.voxelSize = voxel;
    im.stats.bandVoxels = band;
    im.stats.estimatedPeakBytes = estimate;
    if (estimate > params.memoryLimitGiB * kGiB) {
        const double fit = voxel * std::sqrt(estimate / (params.memoryLimitGiB * kGiB));
        throw core::InputError("blend field at voxel size " + core::formatNumber(voxel) + " with a band of " +
                               core::formatNumber(band) + " voxels would need ~" +
                               core::formatNumber(std::round(estimate / kGiB * 100) / 100) +
                               " GiB, more than the limit " + core::formatNumber(params.memoryLimitGiB) +
                               " GiB; use a larger voxel size (about " + core::formatNumber(fit) +
                               ") or a narrower band");
    }
    std::call_once(vdbInitOnce, [] { openvdb::initialize(); });

    ProgressInterrupter interrupter(progress);
    std::vector<openvdb::FloatGrid::Ptr> levelSets(count);
    im.polyFace.resize(count);
    im.index.resize(count);
    const double perInput = 0.8 / double(count);
    for (std::size_t i = 0; i < count; ++i) {
        const double p0 = 0.05 + perInput * double(i);
        const core::Mesh& m = im.inputs[i].mesh;
        progress.report(p0, "unsigned distance");
        // 2. Unsigned distance with the closest-polygon index grid.
        std::vector<openvdb::Vec3d> points;
        points.reserve(m.vertexCount());
        for (const auto& v : m.vertices) points.push_back(im.xform->worldToIndex(openvdb::Vec3d(v.x(), v.y(), v.z())));
        std::vector<openvdb::Vec4I> polygons;
        auto& polyFace = im.polyFace[i];
        for (core::Index f : im.faces[i]) {
            const auto fv = m.face(f);
            if (fv.size() == 4) {
                polygons.emplace_back(fv[0], fv[1], fv[2], fv[3]);
                polyFace.push_back(f);
            } else {
                for (std::size_t k = 1; k + 1 < fv.size(); ++k) {
                    polygons.emplace_back(fv[0], fv[k], fv[k + 1], openvdb::util::INVALID_IDX);
                    polyFace.push_back(f);
                }
            }
        }
        auto index = openvdb::Int32Grid::create(std::numeric_limits<openvdb::Int32>::min());
        openvdb::FloatGrid::Ptr dist;
        try {
            dist = openvdb::tools::meshToVolume<openvdb::FloatGrid>(
                interrupter, IndexSpaceMesh{points, polygons}, *im.xform, float(band), float(band),
                openvdb::tools::UNSIGNED_DISTANCE_FIELD, index.get());
        } catch (const std::bad_alloc&) {
            throw core::InputError(inputLabel(i, count) + ": out of memory building the distance field; use a larger voxel size");
        }
        progress.check();
        // 3. Sign by the winding number of the field faces, a block of leaves at a time.
        progress.report(p0 + 0.3 * perInput, "winding numbers");
        const WindingNumber winding(m, im.faces[i], params.winding);
        {
            openvdb::tree::LeafManager<openvdb::FloatTree> leaves(dist->tree());
            const std::size_t L = leaves.leafCount(), block = 2048;
            std::vector<Eigen::Vector3d> centres;
            for (std::size_t b0 = 0; b0 < L; b0 += block) {
                const std::size_t b1 = std::min(L, b0 + block);
                centres.clear();
                for (std::size_t l = b0; l < b1; ++l)
                    for (auto it = leaves.leaf(l).cbeginValueOn(); it; ++it) {
                        const openvdb::Vec3d w = im.xform->indexToWorld(it.getCoord());
                        centres.emplace_back(w.x(), w.y(), w.z());
                    }
                core::SubProgress sub(progress, p0 + perInput * (0.3 + 0.3 * double(b0) / double(L)),
                                      p0 + perInput * (0.3 + 0.3 * double(b1) / double(L)));
                const std::vector<double> wn = winding.windingNumbers(centres, sub);
                std::size_t k = 0;
                for (std::size_t l = b0; l < b1; ++l)
                    for (auto it = leaves.leaf(l).beginValueOn(); it; ++it, ++k)
                        if (wn[k] > 0.5) it.setValue(-it.getValue());
            }
        }
        // 4. Re-extract the closed surface and re-sign it as a proper level set.
        progress.report(p0 + 0.6 * perInput, "re-extraction");
        std::vector<openvdb::Vec3s> isoPoints;
        std::vector<openvdb::Vec3I> isoTriangles;
        std::vector<openvdb::Vec4I> isoQuads;
        openvdb::tools::volumeToMesh(*dist, isoPoints, isoTriangles, isoQuads, 0.0, 0.0);
        dist.reset();
        if (isoQuads.empty() && isoTriangles.empty())
            throw core::InputError(inputLabel(i, count) +
                                   ": the field faces enclose no volume (their winding number never exceeds 1/2); "
                                   "a flat patch cannot be blended");
        progress.check();
        try {
            levelSets[i] = openvdb::tools::meshToLevelSet<openvdb::FloatGrid>(interrupter, *im.xform, isoPoints,
                                                                              isoTriangles, isoQuads, float(band));
        } catch (const std::bad_alloc&) {
            throw core::InputError(inputLabel(i, count) + ": out of memory re-signing the field; use a larger voxel size");
        }
        progress.check();
        im.stats.activeVoxels[i] = std::size_t(levelSets[i]->activeVoxelCount());
        im.index[i] = index;
    }

    // 5.–6. Select-value fields and the blended field.
    progress.report(0.85, "blending");
    openvdb::FloatGrid::Ptr field;
    if (count == 1) {
        field = levelSets[0];
    } else {
        field = levelSets[0]->deepCopy();
        field->tree().topologyUnion(levelSets[1]->tree());
        const double t = params.threshold;
        const bool unionMode = params.unionMode;
        const Impl& cim = im;
        openvdb::tree::LeafManager<openvdb::FloatTree> leaves(field->tree());
        tbb::parallel_for(tbb::blocked_range<std::size_t>(0, leaves.leafCount(), 16), [&](const auto& range) {
            auto f1 = levelSets[0]->getConstAccessor();
            auto f2 = levelSets[1]->getConstAccessor();
            auto i1 = cim.index[0]->getConstAccessor();
            auto i2 = cim.index[1]->getConstAccessor();
            std::vector<double> w;
            for (std::size_t l = range.begin(); l != range.end(); ++l) {
                for (auto it = leaves.leaf(l).beginValueOn(); it; ++it) {
                    const openvdb::Coord ijk = it.getCoord();
                    const double F1 = f1.getValue(ijk), F2 = f2.getValue(ijk);
                    double value;
                    if (unionMode) {
                        value = std::min(F1, F2);
                    } else {
                        const openvdb::Vec3d x(ijk.x(), ijk.y(), ijk.z());
                        const openvdb::Vec3d wp = cim.xform->indexToWorld(ijk);
                        const core::Vec3 p(wp.x(), wp.y(), wp.z());
                        const FieldOrigin o1 = cim.originAt(0, x, p, i1, w);
                        const FieldOrigin o2 = cim.originAt(1, x, p, i2, w);
                        const double S1 = o1.select, S2 = o2.select;
                        if (S1 >= t && S2 >= t) value = overlapBlend(F1, F2, S1, S2, o1.distance, o2.distance);
                        else if (S1 >= t && S2 < t) value = F1;                     // eq. 4.5
                        else if (S1 < t && S2 >= t) value = F2;                     // eq. 4.6
                        else if (S1 <= 1 - t && S2 <= 1 - t) value = 0.5 * (F1 + F2);  // eq. 4.7
                        else value = (S1 * F1 + S2 * F2) / (S1 + S2);                // eq. 4.4
                    }
                    it.setValue(float(value));
                }
            }
        });
        progress.check();
    }
    levelSets.clear();
    field->setName("blended_field");
    im.field = field;
    im.stats.blendedVoxels = std::size_t(field->activeVoxelCount());
    im.stats.memoryBytes = field->memUsage();
    for (const auto& g : im.index) im.stats.memoryBytes += g->memUsage();
    progress.report(1.0, "blending");
}

BlendField::~BlendField() = default;
BlendField::BlendField(BlendField&&) noexcept = default;
BlendField& BlendField::operator=(BlendField&&) noexcept = default;

core::Mesh BlendField::closedSurface() const
{
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> triangles;
    std::vector<openvdb::Vec4I> quads;
    openvdb::tools::volumeToMesh(*impl_->field, points, triangles, quads, 0.0, impl_->params.adaptivity);
    core::Mesh mesh = fromVdb(points, triangles, quads);
    mesh.units = impl_->inputs.front().mesh.units;
    return mesh;
}

double BlendField::value(const core::Vec3& p) const
{
    const openvdb::FloatGrid& grid = *impl_->field;
    const openvdb::Vec3d x = grid.transform().worldToIndex(openvdb::Vec3d(p.x(), p.y(), p.z()));
    float v = 0.0f;
    openvdb::tools::BoxSampler::sample(grid.tree(), x, v);
    return v;
}

std::array<FieldOrigin, 2> BlendField::origin(const core::Vec3& p) const
{
    std::array<FieldOrigin, 2> out;
    const openvdb::Vec3d x = impl_->xform->worldToIndex(openvdb::Vec3d(p.x(), p.y(), p.z()));
    std::vector<double> w;
    for (std::size_t i = 0; i < impl_->index.size(); ++i) {
        auto acc = impl_->index[i]->getConstAccessor();
        out[i] = impl_->originAt(i, x, p, acc, w);
    }
    return out;
}

const std::vector<BlendInput>& BlendField::inputs() const { return impl_->inputs; }
const std::vector<core::Index>& BlendField::fieldFaceList(int input) const { return impl_->faces.at(std::size_t(input)); }
FieldStatistics BlendField::statistics() const { return impl_->stats; }

BlendSurface extractBlendSurface(const BlendField& field, core::Progress& progress)
{
    progress.report(0.0, "isosurface");
    BlendSurface out;
    out.closed = field.closedSurface();
    progress.report(0.5, "refining");
    const core::Mesh& closed = out.closed;
    const std::size_t V = closed.vertexCount();
    std::vector<std::array<FieldOrigin, 2>> origins(V);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, V, 256), [&](const auto& range) {
        for (std::size_t v = range.begin(); v != range.end(); ++v) origins[v] = field.origin(closed.vertices[v]);
    });
    progress.check();
    const auto& inputs = field.inputs();
    const double onFace = field.statistics().voxelSize * kOnFaceVoxels;
    std::vector<std::int8_t> originInput(V, -1);
    std::vector<std::uint8_t> deleted(V, 0);
    for (std::size_t v = 0; v < V; ++v) {
        int best = -1;
        for (std::size_t i = 0; i < inputs.size(); ++i)
            if (origins[v][i].face >= 0 && (best < 0 || origins[v][i].distance < origins[v][best].distance))
                best = int(i);
        originInput[v] = std::int8_t(best);
        // The seed deletes a vertex whose origin polygon is preserved. With two inputs, only
        // where the vertex lies on that face (within onFace, 1 voxel): between close inputs
        // (a replace whose cuts are near each other, a donor's cut beside the receiver's
        // preserved shoulder, whose S = 1 ring reaches it) the blend of both passes beside
        // a preserved face, and deleting it punched holes in the new surface or cut it
        // along its length (one border loop along both cuts, issue #8). With one input,
        // the seed's rule as is: the re-extracted surface may run more than a voxel off the
        // ring faces it follows, and nothing else is near.
        if (best >= 0 && inputs[best].faceClass[std::size_t(origins[v][best].face)] == FaceClass::Preserved)
            deleted[v] = inputs.size() == 1 || origins[v][best].distance <= onFace;
    }
    std::vector<std::size_t> candidateFaces;
    for (std::size_t f = 0; f < closed.faceCount(); ++f) {
        bool keep = true;
        for (core::Index v : closed.face(f)) keep = keep && !deleted[v];
        if (keep) candidateFaces.push_back(f);
    }
    // A remaining component none of whose vertices comes from a face that is not preserved
    // holds no new surface: it is a closure the winding number added beyond the ring of
    // preserved faces (its vertices lie away from every face, so they were not deleted).
    std::vector<core::Index> parent(V);
    for (std::size_t v = 0; v < V; ++v) parent[v] = static_cast<core::Index>(v);
    auto find = [&](core::Index x) {
        while (parent[x] != x) x = parent[x] = parent[parent[x]];
        return x;
    };
    for (std::size_t f : candidateFaces) {
        const auto idx = closed.face(f);
        for (std::size_t k = 1; k < idx.size(); ++k) {
            const core::Index a = find(idx[0]), b = find(idx[k]);
            if (a != b) parent[std::max(a, b)] = std::min(a, b);
        }
    }
    std::vector<std::uint8_t> newSurface(V, 0);
    for (std::size_t f : candidateFaces)
        for (core::Index v : closed.face(f)) {
            const int i = originInput[v];
            if (i >= 0 && inputs[std::size_t(i)].faceClass[std::size_t(origins[v][std::size_t(i)].face)] !=
                              FaceClass::Preserved)
                newSurface[find(v)] = 1;
        }
    std::vector<std::uint8_t> used(V, 0);
    std::vector<std::size_t> keptFaces;
    for (std::size_t f : candidateFaces) {
        if (!newSurface[find(closed.face(f)[0])]) continue;
        keptFaces.push_back(f);
        for (core::Index v : closed.face(f)) used[v] = 1;
    }
    std::vector<core::Index> remap(V, 0);
    for (std::size_t v = 0; v < V; ++v) {
        if (!used[v]) continue;
        remap[v] = out.surface.addVertex(closed.vertices[v]);
        out.closedVertex.push_back(static_cast<core::Index>(v));
        out.originInput.push_back(originInput[v]);
        out.origins.push_back(origins[v]);
    }
    std::vector<core::Index> face;
    for (std::size_t f : keptFaces) {
        face.clear();
        for (core::Index v : closed.face(f)) face.push_back(remap[v]);
        out.surface.addFace(face);
    }
    out.surface.units = closed.units;
    progress.report(1.0, "refining");
    return out;
}

} // namespace fresa::composer
