// Fresa — the saliency brush of the Plan workspace (seed A.3.3, Fig. A.6d): the user paints
// the areas that matter on the segmentation mesh, which raises their per-face saliency to 1,
// and the planner is re-run with the painted values (--saliency-file). No Qt or VTK here:
// the view picks the point, this class finds and changes the faces.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Face lookup: a uniform grid over the face centroids (CSR: the faces of each cell, in
// ascending face order), so a dab touches only the cells its sphere overlaps; on the kitten
// (148K faces) a dab of a few mm visits a few hundred faces instead of all of them.
#pragma once

#include "fresa/core/mesh.hpp"

#include <cstdint>
#include <filesystem>
#include <span>
#include <vector>

namespace fresa::app {

class SaliencyBrush {
public:
    /// `mesh` (mm, any polygons; only its faces' centroids are kept) and its computed
    /// per-face saliency `computed` (one value per face, each in [0, 1]: the values the
    /// plan used, e.g. cam::segmentationMesh's face scalars). Throws core::InputError when
    /// the sizes differ or a value is outside [0, 1] (or not finite).
    SaliencyBrush(const core::Mesh& mesh, std::vector<double> computed);

    std::size_t faceCount() const { return centroids_.size(); }
    /// The centroid (mean of its vertices, mm) of face `f`.
    const core::Vec3& centroid(std::size_t f) const { return centroids_[f]; }

    /// The faces whose centroid lies within `radius` mm of `centre` (distance <= radius),
    /// in ascending order. radius < 0 or not finite -> none.
    std::vector<std::uint32_t> facesWithin(const core::Vec3& centre, double radius) const;

    /// Paints a dab: the faces within `radius` mm of `centre` get saliency 1 and are marked
    /// painted. Returns how many faces became painted (already painted ones do not count).
    std::size_t paint(const core::Vec3& centre, double radius);
    /// Erases a dab: the painted faces within `radius` mm of `centre` go back to their
    /// computed value. Returns how many faces were unpainted.
    std::size_t erase(const core::Vec3& centre, double radius);
    /// Every face back to its computed value.
    void clear();

    /// The faces whose value the last paint/erase/clear changed or (un)marked, ascending
    /// (for an incremental recolouring of the view).
    const std::vector<std::uint32_t>& lastChanged() const { return lastChanged_; }
    /// Per face: 1 where painted, the computed value elsewhere. Each in [0, 1].
    const std::vector<double>& values() const { return values_; }
    const std::vector<double>& computed() const { return computed_; }
    bool painted(std::size_t f) const { return painted_[f] != 0; }
    std::size_t paintedCount() const { return paintedCount_; }

private:
    std::vector<core::Vec3> centroids_;
    std::vector<double> computed_, values_;
    std::vector<std::uint8_t> painted_;
    std::size_t paintedCount_ = 0;
    std::vector<std::uint32_t> lastChanged_;
    // The grid: origin, cell size (mm), cells per axis, CSR cell -> faces.
    core::Vec3 origin_ = core::Vec3::Zero();
    double cell_ = 1.0;
    int dims_[3] = {1, 1, 1};
    std::vector<std::uint32_t> cellStart_, cellFaces_;
    int cellIndex(double v, int axis) const;
};

/// Writes `values` (one per face, each in [0, 1]) as a saliency file in the format
/// cam::readFaceSaliency reads (cam::writeFaceSaliency: atomic, via a temporary beside the
/// target) to a new file "saliency-<n>.txt" in `dir` (created if needed; default: the
/// system temporary directory's "fresa-saliency-<pid>"), a new name on every call so a
/// re-plan never reads a half-replaced file. Returns the file's path. Throws
/// core::OutputError when the folder or the file cannot be written or a value is out of
/// range.
std::filesystem::path writeBrushSaliency(std::span<const double> values, const std::filesystem::path& dir = {});

} // namespace fresa::app
