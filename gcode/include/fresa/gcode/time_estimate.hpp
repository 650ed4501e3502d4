// Fresa — run-time estimate of a G-code program: a look-ahead motion planner with trapezoidal velocity profiles.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// Issue 4 ("Time estimate"): the setup sheet and each program's header give the operator an
// estimated time computed with the machine's accelerations, not just length / feed (the seed
// took its times from Fusion 360 for the Stepcraft 2840, seed A.4.1). The input is the
// interpreter's canonical move list (interpreter.hpp), so the estimate sees exactly what the
// verification and the preview see (STYLE.md 6).
//
// The planner is grbl's (and grblHAL's), computed in closed form:
//   - Path space. Every motion move is a straight block in the 4-D space X Y Z A (mm, mm, mm,
//     degrees), with length L = |d| and unit direction u = d / L, a degree counting as a
//     millimetre as grbl and grblHAL count a rotary axis. Speeds along a block are in these
//     units per second.
//   - Nominal speed (the cruise speed of a block). Feed moves follow the interpreter's feed
//     convention (LinuxCNC's): F mm/min applies to the XYZ path length and A moves in
//     proportion, so the block lasts |dXYZ| / F; a move with no XYZ motion (pure A) runs at F
//     deg/min. G93 (inverse time) moves last their programmed 1 / F minutes
//     (Move::inverseTimeFeed): nominal speed = L / duration. Rapids (and G28/G30 legs) run at
//     the fastest speed at which no axis exceeds its maxRate. Every nominal speed is then
//     clamped so that speed * |u_i| <= maxRate_i on every axis.
//   - Acceleration along a block: the largest a with a * |u_i| <= maxAccel_i on every axis.
//   - Junction speed between consecutive blocks (grbl's junction deviation): with theta the
//     angle between the reversed incoming direction and the outgoing direction (180 degrees
//     on a straight line, 90 at a right-angle corner, 0 at a reversal),
//         v_j^2 = a_j * junctionDeviation * sin(theta/2) / (1 - sin(theta/2)),
//     where a_j is the acceleration limit along u_out - u_in (grbl's junction vector); v_j is
//     unlimited on a straight line, and in every case at most both blocks' nominal speeds.
//     The speed is 0 at the start and end of the program and at every event that stops the
//     machine: dwell, pause (M0/M1), tool change, spindle on/off, program end.
//   - Backward pass (a block's entry speed is at most what it can decelerate from, over its
//     length, to its exit speed), forward pass (at most what it can reach from its entry),
//     then each block's time in closed form: trapezoid (accelerate, cruise, decelerate) or
//     triangle (the nominal speed is never reached).
// The look-ahead is exact but bounded: blocks are planned in chunks, and a chunk's prefix is
// committed up to the last block whose entry speed is already at its junction limit (its
// value cannot change whatever follows). Time and memory are linear in the number of moves;
// the result is bit-for-bit the same whatever the chunking, and deterministic.
#pragma once

#include "fresa/core/params.hpp"
#include "fresa/gcode/interpreter.hpp"

#include <array>
#include <span>
#include <vector>

namespace fresa::core {
class Progress;
}

namespace fresa::gcode {

/// The machine's motion limits. Index 0..3 = X Y Z A. Plain struct; no defaults for the
/// per-axis limits (they come from the machine profile), defaults as written for the rest.
struct MotionLimits {
    /// Maximum rate per axis, X Y Z in mm/min and A in deg/min (each > 0, finite). Also the
    /// rapid rates: a rapid runs at the fastest speed at which no axis exceeds its rate.
    std::array<double, 4> maxRate{};
    /// Maximum acceleration per axis, X Y Z in mm/s^2 and A in deg/s^2 (each > 0, finite).
    std::array<double, 4> maxAccel{};
    /// grbl's junction deviation (its $11), mm, >= 0: how fast corners are taken. 0 stops at
    /// every corner; 0.01 is grbl's default.
    double junctionDeviation = 0.01;
    /// Operator time counted per operator stop (M6 tool change or M0/M1 pause; an M6 and the
    /// M0 right after it count once), seconds, >= 0. Reported in TimeEstimate::operatorSeconds,
    /// not in totalSeconds.
    double toolChangeSeconds = 30.0;
    /// Time for the spindle to reach speed after each start (M3/M4 with the spindle off, or a
    /// reversal of direction), seconds, >= 0. Counted in totalSeconds.
    double spindleSpinUpSeconds = 2.0;
};

/// The table of MotionLimits' scalar fields (CLI flags, project files); the per-axis arrays
/// come from the machine profile.
const core::ParamTable<MotionLimits>& motionLimitsParamTable();

/// Throws core::UsageError naming the field when a limit is out of range or not finite
/// (maxRate/maxAccel <= 0, junction deviation or times < 0, NaN). estimateTime calls it.
void validateMotionLimits(const MotionLimits& limits);

struct TimeEstimate {
    double totalSeconds = 0.0;    ///< cutting + rapid + dwell + spin-up (operator stops excluded), s
    double cuttingSeconds = 0.0;  ///< Feed and ArcFeed moves (G1, G2/G3 chords), s
    double rapidSeconds = 0.0;    ///< Rapid and Home moves (G0, G28/G30), s
    double dwellSeconds = 0.0;    ///< G4 dwells, s
    double spinUpSeconds = 0.0;   ///< spindle starts x MotionLimits::spindleSpinUpSeconds, s
    double operatorSeconds = 0.0; ///< pauses x MotionLimits::toolChangeSeconds, s (not in totalSeconds)
    /// Operator stops: runs of consecutive ToolChange/Pause events with no motion or dwell
    /// between them (UCCNC's "T1 M6" then "M0" is one stop).
    int pauses = 0;
    int toolChanges = 0;   ///< ToolChange events (M6)
    int spindleStarts = 0; ///< spindle starts counted for spin-up
    /// Per input move, the seconds it adds to totalSeconds: its motion time for motion moves,
    /// the dwell for Dwell, the spin-up for a spindle start, 0 for the other events. Same size
    /// and order as the input; the entries add up to totalSeconds (up to rounding).
    std::vector<double> moveSeconds;
    /// For comparison, the usual estimate with no acceleration: sum of length / programmed
    /// feed (XYZ length / F, |dA| / F for pure A, the programmed duration for G93, length /
    /// rapid speed for rapids) plus the dwells, s. Never more than totalSeconds.
    double naiveSeconds = 0.0;
};

/// Estimates the run time of `moves` (interpreter order, machine coordinates, mm and degrees)
/// on a machine with `limits` (see the top of this file). Reports progress as the fraction
/// of moves done ("time estimate") when `progress` is given; a cancel there throws
/// core::Cancelled. Throws core::UsageError for bad limits (validateMotionLimits) and
/// core::InputError naming the move (index and source line) for a move with non-finite
/// coordinates, a feed move with feed <= 0 (G94) or inverseTimeFeed <= 0 (G93), or a dwell
/// with negative or non-finite seconds.
TimeEstimate estimateTime(std::span<const Move> moves, const MotionLimits& limits, core::Progress* progress = nullptr);

} // namespace fresa::gcode
