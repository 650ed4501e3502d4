// Fresa tests — a BlendInput's select values from a function of height, and its face
// classes by the seed's rule on the mean select value (preserved 1, discarded 0, blended
// between): the synthetic inputs of the field, stitching and weight-transfer tests.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/composer/blend_field.hpp"

namespace fresa::composer_test {

/// Fills in.select with s(z) per vertex of in.mesh and in.faceClass from the face means.
template <class Select>
void selectByHeight(composer::BlendInput& in, Select s)
{
    in.select.clear();
    in.faceClass.clear();
    for (const auto& p : in.mesh.vertices) in.select.push_back(s(p.z()));
    for (std::size_t f = 0; f < in.mesh.faceCount(); ++f) {
        double mean = 0;
        for (core::Index i : in.mesh.face(f)) mean += in.select[i];
        mean /= double(in.mesh.faceSize(f));
        in.faceClass.push_back(mean >= 1 - 1e-12 ? composer::FaceClass::Preserved
                               : mean <= 1e-12   ? composer::FaceClass::Discarded
                                                 : composer::FaceClass::Blended);
    }
}

} // namespace fresa::composer_test
