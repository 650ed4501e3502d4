// Fresa cam (private) — the rotation about the stock axis and the rounded numbers that the job, the fabrication sequence and the verification share.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include "fresa/core/params.hpp"

#include <Eigen/Core>

#include <cmath>
#include <numbers>
#include <string>

namespace fresa::cam::detail {

/// Rotation by `deg` degrees about +X (right-handed): the A axis turning the stock frame.
inline Eigen::Matrix3d rotX(double deg)
{
    const double a = deg * (std::numbers::pi / 180.0), c = std::cos(a), s = std::sin(a);
    Eigen::Matrix3d r;
    r << 1, 0, 0, 0, c, -s, 0, s, c;
    return r;
}

/// `v` rounded to `decimals` places, in core::formatNumber's shortest form ("12.5", not "12.50").
inline std::string roundedText(double v, int decimals)
{
    const double s = std::pow(10.0, decimals);
    return core::formatNumber(std::round(v * s) / s);
}

} // namespace fresa::cam::detail
