// Fresa — a rigged character: mesh, skeleton (joint tree with rest poses) and skinning weights.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The seed's character model C = (M, S, W) (seed 4.2, "Input"): M the surface mesh, S the
// skeleton (joints and their connectivity), W: V x J -> [0, 1] the skinning weights with
// sum_j W(v, j) = 1 for every vertex (seed 4.2.2, the requirement stated before eq. 4.1).
//
// Conventions:
// - Lengths are in the file's own unit (core::Mesh::units says it when known; glTF is in
//   metres by its specification, FBX/X/Collada in whatever the artist used). Nothing is
//   scaled on load; the LoadReport gives the bounding box.
// - All positions and transforms are in one "model frame": the space of the bind pose, in
//   which the mesh vertices are given. Transforms are 4x4 affine matrices acting on column
//   vectors (p' = M * [p; 1]), as in glTF and Eigen.
// - The mesh keeps the artist's polygons (quads, triangles, n-gons; possibly open,
//   non-manifold, with several components). Vertex v's influences are
//   `weights.influences(v)`, sorted by decreasing weight (ties: increasing joint index).
#pragma once

#include "fresa/core/mesh.hpp"

#include <Eigen/Core>

#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace fresa::composer {

using Matrix4 = Eigen::Matrix4d;

/// One skeleton joint. `parent` is the index of the parent joint, -1 for a root.
struct Joint {
    std::string name;                        ///< unique within a character (made unique on load)
    int parent = -1;
    Matrix4 localRest = Matrix4::Identity();   ///< rest pose relative to the parent (a root: to the model frame)
    Matrix4 globalRest = Matrix4::Identity();  ///< rest pose in the model frame = parent.globalRest * localRest
    /// Model (bind) space -> joint space at bind time. Usually globalRest^-1; when the file's
    /// rest pose differs from its bind pose the two differ (the loader warns).
    Matrix4 inverseBind = Matrix4::Identity();

    bool operator==(const Joint&) const = default;
};

/// One (joint, weight) pair of a vertex.
struct Influence {
    std::uint32_t joint = 0;
    double weight = 0.0;
    bool operator==(const Influence&) const = default;
};

/// Sparse per-vertex weights in compressed rows: the influences of vertex v are
/// entries[start[v] .. start[v+1]). `start` has #V+1 entries (start[0] == 0).
struct SkinWeights {
    std::vector<std::uint32_t> start{0};
    std::vector<Influence> entries;

    std::size_t vertexCount() const { return start.size() - 1; }
    std::span<const Influence> influences(std::size_t v) const
    {
        return {entries.data() + start[v], start[v + 1] - start[v]};
    }
    /// Appends the next vertex's influences (any order, duplicates allowed until normalised).
    void addVertex(std::span<const Influence> influences);
    /// Sum of the weights of vertex v.
    double sum(std::size_t v) const;

    bool operator==(const SkinWeights&) const = default;
};

struct Character {
    std::string name;  ///< file stem ("BCN_Epileptic"); inputs are named by it on the CLI
    core::Mesh mesh;
    std::vector<Joint> joints;
    SkinWeights weights;  ///< one row per mesh vertex

    bool operator==(const Character&) const = default;
};

/// Result of normaliseWeights.
struct WeightNormalisation {
    std::size_t vertices = 0;          ///< vertices looked at
    std::size_t offVertices = 0;       ///< vertices whose weights did not sum to 1 within the tolerance
    double maxDeviation = 0.0;         ///< max |sum - 1| over the vertices that had weights
    std::size_t unweightedVertices = 0;  ///< vertices without any positive weight (left empty)
    std::size_t droppedZeroWeights = 0;  ///< zero entries removed
    std::size_t mergedDuplicates = 0;    ///< duplicate joint entries of one vertex summed
};

/// Makes every vertex's weights sum to 1 (seed 4.2.2): merges duplicate joints of a vertex,
/// drops zero weights, divides by the sum and sorts by decreasing weight. A vertex counts
/// as "off" when |sum - 1| > tolerance before normalising. Vertices without a positive
/// weight stay empty. Preconditions: weights finite and >= 0 (validateCharacter).
WeightNormalisation normaliseWeights(SkinWeights& weights, double tolerance = 1e-4);

/// Recomputes every joint's globalRest from the localRest chain (parents first).
/// Precondition: the parent links form a forest (validateCharacter).
void updateGlobalRest(std::vector<Joint>& joints);

/// Indices of the root joints (parent == -1), in increasing order.
std::vector<int> rootJoints(const std::vector<Joint>& joints);
/// children[j] = indices of the joints whose parent is j, in increasing order.
std::vector<std::vector<int>> jointChildren(const std::vector<Joint>& joints);
/// Joint depth (roots 0). Precondition: a forest.
std::vector<int> jointDepths(const std::vector<Joint>& joints);

/// Number of vertices each joint influences with a positive weight.
std::vector<std::size_t> influencedVertexCounts(const Character& character);

/// Throws core::InputError(source, ...) when the mesh fails core::Mesh::validate, the
/// skeleton is empty, a parent index is out of range, the parent links contain a cycle
/// (the skeleton must be a forest; one or more roots), joint names are empty or repeated,
/// a transform is not finite, the weights have not one row per vertex, or a weight names
/// a joint out of range or is not finite or is negative.
void validateCharacter(const Character& character, const std::string& source);

/// Result of orientClosedComponentsOutward.
struct OrientationRepair {
    std::size_t components = 0;         ///< edge-connected components of the mesh
    std::size_t closedComponents = 0;   ///< of them closed, manifold and consistently oriented
    std::size_t flippedComponents = 0;  ///< of those, inside out (negative volume): reversed
    std::size_t flippedFaces = 0;       ///< faces of the flipped components
};

/// Makes every closed component of `mesh` face outward. A component (faces connected
/// through edges) whose every edge is used by exactly two of its faces in opposite
/// directions and whose signed volume (divergence theorem over the fan triangles, about
/// the component's vertex centroid) is negative is inside out: the winding number of its
/// faces is -1 inside, so the fields of seed 4.2.3 (sign: w > 1/2) would see no volume.
/// Its faces are reversed in place, keeping each face's first corner ([a, b, c, d] ->
/// [a, d, c, b]); vertices and every other face are untouched. Open, non-manifold or
/// inconsistently oriented components are left as they are (their inside is not defined
/// by their orientation alone). Deterministic.
OrientationRepair orientClosedComponentsOutward(core::Mesh& mesh);

/// Index of the joint named `name`, or -1.
int findJoint(const Character& character, const std::string& name);

/// The joint tree as text, for `fresa skeleton FILE`: a header line, then one line per
/// joint in depth-first order (children in index order), indented by two spaces per depth:
/// "[index] name (N vertices)", N = vertices the joint influences with a positive weight.
std::string skeletonTree(const Character& character);

} // namespace fresa::composer
