// Fresa — loading and saving rigged characters.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Loading (loadCharacter picks the reader by extension):
// - .gltf / .glb through tinygltf (loadGltfCharacter). The first skin is used (others are
//   reported); its joints become the skeleton, a joint's parent being its nearest ancestor
//   node that is also a joint of the skin. Node transforms may be TRS or matrix. Every
//   primitive (triangles, strips, fans) of every node that uses the skin is merged into
//   one mesh with index offsets; JOINTS_n/WEIGHTS_n (n = 0, 1, ...) give the weights;
//   a missing inverseBindMatrices means identity matrices. Positions are taken as stored:
//   they are in the skin's bind space. The skinned mesh node's own transform is ignored,
//   as glTF 2.0 specifies for skinned meshes (section 5.25 / "Skins"); a non-identity one
//   is reported. Nodes with a mesh and no skin are skipped (reported).
// - anything else (FBX, X, Collada .dae, ...) through assimp (loadAssimpCharacter), with
//   aiProcess_JoinIdenticalVertices after removing normals, UVs, colours and tangents (so
//   the surface is connected where the artist's vertices coincide) and WITHOUT
//   triangulation, so quads stay quads. Bones are matched to scene nodes by name; the
//   skeleton is every bone node plus the nodes between the bones and their lowest common
//   ancestor, in depth-first order. Each mesh instance is moved into the model frame by its
//   node's global transform (winding reversed under a mirroring transform) and its bones'
//   offset matrices are carried to that frame; all meshes are merged into one. A mesh
//   without bones is bound rigidly (weight 1) to its nearest joint ancestor (reported).
//   Points and lines are dropped (reported).
// Both: closed components whose faces point inward are reversed (LoadOptions::orientOutward,
// reported). The skeleton is placed in the bind pose, where the mesh is: a joint with an inverse
// bind matrix B gets globalRest = B^-1, the others keep their rest transform relative to
// their parent; localRest follows. Files whose rest pose differs from the bind pose
// (BCN_Epileptic.X's nodes are rotated 90 degrees from its mesh, simple_skin.gltf's joints
// sit 0.5 off) are reported. Weights are normalised to sum 1 (reported: how many vertices were off, by how
// much), joint names made unique (reported), and the result validated
// (validateCharacter). Lengths keep the file's unit. Errors: core::InputError naming the
// file (missing, unreadable, corrupt, "has no skin", out-of-range indices).
//
// Saving (saveCharacterGltf): glTF 2.0, .gltf (JSON + "<stem>.bin" beside it) or .glb
// (one binary file), chosen by extension. Joints are nodes 0..J-1 (node matrix = localRest),
// then one mesh node (identity transform) with skin 0 (inverseBindMatrices = the joints'
// inverseBind, skeleton = the root when there is one). The mesh is fan-triangulated
// (glTF has no polygons), positions float32, JOINTS_0 unsigned short, WEIGHTS_0 float32
// with the 4 largest influences per vertex, renormalised (truncation is reported).
// The artist's polygon layout is kept in an OBJ beside the output ("<stem>.obj", written
// by core::writeMesh, same vertex order as the glTF); the glTF names it in
// meshes[0].extras.fresaPolygonLayout. Every file is written atomically (temp + rename).
// The output is deterministic (same character -> same bytes).
#pragma once

#include "fresa/composer/character.hpp"
#include "fresa/core/progress.hpp"

#include <filesystem>
#include <string>
#include <vector>

namespace fresa::composer {

struct LoadOptions {
    /// |sum of weights - 1| above which a vertex is reported as not normalised.
    double weightTolerance = 1e-4;
    /// Reverse the faces of closed components that are inside out (negative volume; see
    /// orientClosedComponentsOutward in character.hpp), reported as a warning. The fields of
    /// the composition and the fabrication mesh need outward faces: FBX/animation_with_skeleton.fbx
    /// (assimp-testmodels) is such a closed, inward-facing character.
    bool orientOutward = true;
};

struct LoadReport {
    std::string reader;  ///< "tinygltf" or "assimp"
    std::size_t vertices = 0, faces = 0, joints = 0, roots = 0;
    std::size_t quads = 0, triangles = 0, otherPolygons = 0;
    core::BoundingBox bounds;  ///< of the mesh, in the file's unit
    WeightNormalisation normalisation;
    /// Everything that was repaired, skipped or looks wrong but did not stop the load
    /// (several roots, off weights, skipped meshes, renamed joints, bind != rest pose...).
    std::vector<std::string> warnings;
};

/// Loads a rigged character by extension (.gltf/.glb: tinygltf; others: assimp).
/// Throws core::InputError. With a progress, reports "reading" / "skeleton" / "weights"
/// and honours cancel (core::Cancelled).
Character loadCharacter(const std::filesystem::path& path, const LoadOptions& options = {},
                        LoadReport* report = nullptr, core::Progress* progress = nullptr);
/// glTF 2.0 (.gltf or .glb, by magic) through tinygltf.
Character loadGltfCharacter(const std::filesystem::path& path, const LoadOptions& options = {},
                            LoadReport* report = nullptr, core::Progress* progress = nullptr);
/// Any format assimp reads (FBX, X, Collada, glTF, ...).
Character loadAssimpCharacter(const std::filesystem::path& path, const LoadOptions& options = {},
                              LoadReport* report = nullptr, core::Progress* progress = nullptr);

struct SaveOptions {
    /// Write "<stem>.obj" beside the glTF with the polygons as they are in the mesh.
    bool writePolygonLayout = true;
};

struct SaveReport {
    std::vector<std::filesystem::path> written;  ///< every file written, in writing order
    std::size_t truncatedVertices = 0;  ///< vertices that had more than 4 influences
    double maxDroppedWeight = 0.0;      ///< largest total weight dropped from one vertex
    std::size_t triangles = 0;          ///< triangles in the glTF
    std::size_t unweightedVertices = 0;  ///< vertices without weights, written bound to the first root
};

/// Saves as glTF 2.0 (.gltf + .bin, or .glb). Throws core::InputError when the character
/// fails validateCharacter or has more than 65535 joints, core::OutputError for an
/// unknown extension or a failed write (no half-written file is left).
SaveReport saveCharacterGltf(const Character& character, const std::filesystem::path& path,
                             const SaveOptions& options = {});

namespace detail {
/// Shared end of both readers: unique joint names, weight normalisation, the report's
/// counts and warnings, validateCharacter. Not for other callers.
/// `hasBind[j]`: the file gave joint j an inverse bind matrix (empty: none did).
void finishLoadedCharacter(Character& character, const std::filesystem::path& path, const LoadOptions& options,
                           LoadReport& report, const std::vector<char>& hasBind);
} // namespace detail

} // namespace fresa::composer
