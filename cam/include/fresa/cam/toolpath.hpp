// Fresa — the toolpath of one operation in its setup frame, before it becomes G-code.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// A toolpath is a polyline of tool-tip positions (the lowest point of the cutter, tool axis
// along +Z of the setup frame, millimetres), each reached by one kind of move. The kind
// decides the feed when the toolpath is turned into a gcode::Program:
//   Rapid  G0, only above the material (at the clearance, or in air);
//   Cut    G1 at the cutting feed, in material;
//   Ramp   G1 at the plunge feed: helix or ramp entries, descending into material;
//   Link   G1 at the cutting feed between passes, through already cleared space.
// Setup frame (plan.hpp): the chart looks at +Z, the rotation axis is the X axis.
#pragma once

#include "fresa/core/mesh.hpp"

#include <limits>
#include <vector>

namespace fresa::cam {

enum class MoveKind { Rapid, Cut, Ramp, Link };

/// "rapid", "cut", "ramp", "link".
const char* moveKindName(MoveKind kind);

struct ToolpathMove {
    MoveKind kind = MoveKind::Cut;
    core::Vec3 to = core::Vec3::Zero(); ///< tool-tip target, mm, setup frame
    /// A at the target, degrees (cumulative), for paths that turn the part while cutting
    /// (rotary.hpp); NaN: the setup's fixed A index.
    double a = std::numeric_limits<double>::quiet_NaN();
};

struct Toolpath {
    std::vector<ToolpathMove> moves;

    void add(MoveKind kind, const core::Vec3& to) { moves.push_back({kind, to}); }
    void add(MoveKind kind, const core::Vec3& to, double aDeg) { moves.push_back({kind, to, aDeg}); }
    bool empty() const { return moves.empty(); }
    /// Path length of the moves of one kind, mm, starting from the first move's target;
    /// moves that turn A are measured over the part (chords of the helix).
    double length(MoveKind kind) const;
};

} // namespace fresa::cam
