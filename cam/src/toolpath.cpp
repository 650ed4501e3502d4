// Fresa — toolpath helpers.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/cam/toolpath.hpp"

#include <cmath>
#include <numbers>

namespace fresa::cam {

const char* moveKindName(MoveKind kind)
{
    switch (kind) {
    case MoveKind::Rapid: return "rapid";
    case MoveKind::Cut: return "cut";
    case MoveKind::Ramp: return "ramp";
    case MoveKind::Link: return "link";
    }
    return "?";
}

namespace {

/// The tool point in the frame of the part (the setup's fixed A index): moves that turn A
/// (rotary.hpp) are turned back by their A, so lengths are measured over the part.
core::Vec3 onPart(const ToolpathMove& m)
{
    if (!std::isfinite(m.a)) return m.to;
    const double t = -m.a * std::numbers::pi / 180.0, c = std::cos(t), s = std::sin(t);
    return {m.to.x(), c * m.to.y() - s * m.to.z(), s * m.to.y() + c * m.to.z()};
}

} // namespace

double Toolpath::length(MoveKind kind) const
{
    double total = 0.0;
    for (std::size_t i = 1; i < moves.size(); ++i)
        if (moves[i].kind == kind) total += (onPart(moves[i]) - onPart(moves[i - 1])).norm();
    return total;
}

} // namespace fresa::cam
