// Fresa — the Model workspace's stock preview: where the stock cylinder sits around the
// model once the planner has scaled it (cam/prepare.hpp: uniform scale so the largest
// bounding-box extent is the model height, bounding box centred at the origin) and fitted
// it on the rotation axis (cam::fitOnAxis: smallest enclosing circle of the projection).
// No Qt or VTK here: ModelView draws the result, PlanPanel gives the parameters.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/cam/stock.hpp"
#include "fresa/core/mesh.hpp"

#include <optional>
#include <string>

namespace fresa::app {

/// The planning parameters the preview depends on (their Plan-panel names in brackets).
struct StockPreview {
    double stockDiameter = 60.0;   ///< mm (stock-diameter), > 0
    double stockLength = 100.0;    ///< mm (stock-length), > 0
    double modelHeight = 60.0;     ///< mm (model-height), > 0: largest extent after scaling
    /// The user's rotation axis (axis), in the model's frame, any non-zero length; none:
    /// the planner searches, and the preview shows the model's X axis meanwhile.
    std::optional<core::Vec3> axis;
};

/// The preview in the model's own frame (the file's numbers, as the Model scene draws it).
struct StockPreviewFit {
    /// model-height / largest bounding-box extent: prepared = scale * (x - boxCentre).
    double scale = 1.0;
    core::Vec3 boxCentre = core::Vec3::Zero();  ///< model frame
    core::Vec3 axis = core::Vec3::UnitX();      ///< unit, model frame
    bool userAxis = false;                      ///< axis came from StockPreview::axis
    /// The cylinder in the model's frame: centre (on its axis, half way along), diameter
    /// and length = the stock's size / scale.
    core::Vec3 centre = core::Vec3::Zero();
    double diameter = 0.0, length = 0.0;
    /// The fit in the prepared frame (mm after scaling), as the planner computes it.
    cam::StockFit fit;
    /// Multi-line label: the stock size in mm, the scale, the needed size and the verdict.
    std::string label;
};

/// Computes the preview of `mesh` (its faces' vertices) with `preview`. Throws
/// core::InputError when the mesh has no faces or zero size, or the axis is zero or not
/// finite; core::UsageError when a size is not positive and finite.
StockPreviewFit previewStock(const core::Mesh& mesh, const StockPreview& preview);

} // namespace fresa::app
