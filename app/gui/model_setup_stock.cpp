// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/model_setup_stock.hpp"

#include "gui/text_format.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <cmath>

namespace fresa::app {

StockPreviewFit previewStock(const core::Mesh& mesh, const StockPreview& preview)
{
    for (const double v : {preview.stockDiameter, preview.stockLength, preview.modelHeight}) {
        if (!(v > 0.0) || !std::isfinite(v))
            throw core::UsageError("stock preview: the stock size and the model height must be positive (got " +
                                   fixed(v, 3) + " mm)");
    }
    if (mesh.faceCount() == 0) throw core::InputError("stock preview: the model has no faces");
    // The bounding box of the material (the vertices faces use), as prepare() takes it.
    core::BoundingBox box;
    for (const core::Index v : mesh.faceIndices) box.extend(mesh.vertices[v]);
    const core::Vec3 size = box.size();
    const double largest = std::max({size.x(), size.y(), size.z()});
    if (!(largest > 0.0) || !std::isfinite(largest)) throw core::InputError("stock preview: the model has zero size");

    StockPreviewFit out;
    out.scale = preview.modelHeight / largest;
    out.boxCentre = box.centre();
    out.userAxis = preview.axis.has_value();
    const core::Vec3 axis = preview.axis.value_or(core::Vec3::UnitX());
    if (!axis.allFinite() || !(axis.norm() > 0.0))
        throw core::InputError("stock preview: the rotation axis must be a non-zero direction");
    out.axis = axis.normalized();

    // Scaling is uniform, so fitting the unscaled model in the stock shrunk by the scale is
    // the planner's fit in the model's own frame.
    const cam::Stock shrunk{preview.stockDiameter / out.scale, preview.stockLength / out.scale};
    const cam::StockFit own = cam::fitOnAxis(mesh, out.axis, shrunk);
    out.centre = own.centre;
    out.diameter = shrunk.diameter;
    out.length = shrunk.length;
    cam::StockFit& f = out.fit;
    f.fits = own.fits;
    f.lengthNeeded = own.lengthNeeded * out.scale;
    f.diameterNeeded = own.diameterNeeded * out.scale;
    f.centre = out.scale * (own.centre - out.boxCentre);
    f.centreOffset = out.scale * own.centreOffset;
    f.radialMargin = own.radialMargin * out.scale;
    f.lengthMargin = own.lengthMargin * out.scale;
    f.margin = own.margin * out.scale;

    const auto axisName = [&]() -> std::string {
        for (int i = 0; i < 3; ++i) {
            if (std::abs(std::abs(out.axis[i]) - 1.0) < 1e-12)
                return std::string(out.axis[i] < 0 ? "-" : "") + static_cast<char>('X' + i);
        }
        return "(" + fixed(out.axis.x(), 3) + ", " + fixed(out.axis.y(), 3) + ", " + fixed(out.axis.z(), 3) + ")";
    };
    out.label = "Stock \u00d8" + fixed(preview.stockDiameter, 1) + " x " + fixed(preview.stockLength, 1) + " mm\n" +
                "model scaled x" + fixed(out.scale, 3) + " to " + fixed(preview.modelHeight, 1) + " mm\n" +
                "axis " + axisName() + (out.userAxis ? " (set by hand)" : " (until the search picks one)") + "\n" +
                "needs \u00d8" + fixed(f.diameterNeeded, 1) + " x " + fixed(f.lengthNeeded, 1) + " mm: " +
                (f.fits ? "fits, margin " + fixed(f.margin, 1) + " mm" : std::string("does NOT fit"));
    return out;
}

} // namespace fresa::app
