// Fresa — G-code interpreter: parsed blocks -> canonical moves in machine coordinates.
//
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The one move pipeline shared by verification (material removal), the time estimate and
// the GUI preview (STYLE.md 6, CAMotics' MachineAdapter chain): whatever the program's
// units, offsets and modes, the output is a list of canonical moves in machine coordinates,
// millimetres and degrees, with arcs linearised to a chord tolerance. (The seed drove its
// Stepcraft 2840 through Fusion 360's output, seed A.4.1; parsing the programs back is what
// lets Fresa verify its own G-code before the machine runs it, issue 5.)
//
// Semantics follow LinuxCNC's RS274NGC interpreter:
//   - modal state carried across blocks, initial state G17 G21 G90 G91.1 G94 G54, no motion
//     mode (axis words need a G0..G3 first), feed 0, spindle off, tool 0;
//   - within a block, LinuxCNC's order of execution: comment, feed mode (G93 G94), feed (F),
//     spindle speed (S), tool select (T), tool change (M6), spindle on/off (M3 M4 M5), dwell
//     (G4), plane (G17 G18 G19), units (G20 G21), coordinate system (G54..G59), distance mode
//     (G90 G91, G90.1 G91.1), G10 / G28 / G30, motion (G0..G3, G80) as modified by G53, stop
//     (M0 M1 M2 M30). So F is read in the units in effect *before* a G20/G21 in the same block,
//     as in LinuxCNC; write G20/G21 on its own line;
//   - G94 sets the feed to 0, as LinuxCNC does: program F after (or with) G94;
//   - nothing after M2/M30 is executed (as LinuxCNC); M2/M30 reset G54 G17 G90 G94 M5 and the
//     motion mode to G1;
//   - supported and accepted without effect: G40 G49 (compensation off, which is the only
//     state), G61 G61.1 G64 (path control: trajectory planning only), M7 M8 M9 (coolant).
//   - not supported (an error naming the code): canned cycles, cutter and tool-length
//     compensation, G92, G33, G38.x, G59.x, B C U V W axes, parameters and subroutines.
//
// Errors: a block with an error (unknown code, two codes of one modal group, axis words with
// no motion mode, G1 with zero feed, G93 feed move without F, an arc without centre words,
// an arc whose end radius differs from its start radius...) is reported with its line and
// column and is not executed at all (the state stays as before the block); interpretation
// continues with the next block. Never throws for bad programs.
//
// A axis: degrees, rotating about machine X (ARCHITECTURE.md), never unit-converted, and it
// moves linearly with the other axes within each canonical move (a rotary move of the tool
// relative to the stock therefore follows a helix; the simulator must sweep it as one).
// Feed convention (LinuxCNC's): F applies to the XYZ path length; a move with no XYZ motion
// (pure A) runs at F degrees per minute. In G93 the F word is 1/minutes: the move takes 1/F
// minutes.
#pragma once

#include "fresa/core/params.hpp"
#include "fresa/gcode/parser.hpp"

#include <array>
#include <optional>
#include <vector>

namespace fresa::core {
class Progress;
}

namespace fresa::gcode {

/// X Y Z in mm, A in degrees. Index 0..3 = X Y Z A.
struct Vec4 {
    double x = 0.0, y = 0.0, z = 0.0, a = 0.0;

    double& operator[](int i) { return i == 0 ? x : i == 1 ? y : i == 2 ? z : a; }
    double operator[](int i) const { return i == 0 ? x : i == 1 ? y : i == 2 ? z : a; }
    friend bool operator==(const Vec4&, const Vec4&) = default;
};

enum class Units { Millimetres, Inches };                         ///< G21, G20
enum class DistanceMode { Absolute, Incremental };                ///< G90/G91, and G90.1/G91.1 for arc centres
enum class FeedMode { UnitsPerMinute, InverseTime };              ///< G94, G93
enum class Plane { XY, XZ, YZ };                                  ///< G17, G18, G19
enum class SpindleDirection { Off, Clockwise, CounterClockwise }; ///< M5, M3, M4
enum class MotionMode { None, Rapid, Linear, ArcCW, ArcCCW };     ///< none/G80, G0, G1, G2, G3

/// The interpreter's modal state. Lengths are always held in mm (machine units) whatever
/// G20/G21 says; `units` only says how the program's numbers are read.
struct MachineState {
    Vec4 position; ///< machine coordinates, mm and degrees
    Units units = Units::Millimetres;
    DistanceMode distanceMode = DistanceMode::Absolute;       ///< G90 (default) / G91
    DistanceMode arcDistanceMode = DistanceMode::Incremental; ///< G90.1 / G91.1 (default)
    FeedMode feedMode = FeedMode::UnitsPerMinute;
    Plane plane = Plane::XY;
    MotionMode motion = MotionMode::None;
    std::array<Vec4, 6> workOffsets{}; ///< G54..G59 origins in machine coordinates, mm/deg
    int wcs = 0;                       ///< current work offset: 0 = G54 ... 5 = G59
    double feed = 0.0;                 ///< G94 feed, mm/min (deg/min for pure A moves)
    double inverseTimeFeed = 0.0;      ///< last F in G93, 1/min
    double spindleSpeed = 0.0;         ///< last S, rpm (>= 0)
    SpindleDirection spindle = SpindleDirection::Off;
    int selectedTool = 0; ///< last T
    int tool = 0;         ///< tool in the spindle (set by M6)
    bool ended = false;   ///< M2 or M30 was executed
};

/// One canonical move or machine event. Every move has `start` and `end` in machine
/// coordinates (mm, degrees); for events (dwell, tool change, spindle, pause, end) both are
/// the current position.
struct Move {
    enum Kind {
        Rapid,      ///< G0, and the first leg of G28/G30 (to the intermediate point)
        Feed,       ///< G1
        ArcFeed,    ///< one chord of a linearised G2/G3 arc
        Dwell,      ///< G4 (`seconds`)
        ToolChange, ///< M6 (`tool` is the new tool)
        SpindleOn,  ///< M3/M4, or a new S while the spindle runs (`spindle`)
        SpindleOff, ///< M5
        Pause,      ///< M0, M1
        End,        ///< M2, M30
        Home,       ///< G28/G30: the rapid leg to the stored home position
    } kind = Rapid;
    Vec4 start, end;
    /// Feed rate in effect, mm/min along the XYZ path (deg/min when only A moves). In G93 the
    /// equivalent rate path / duration, so consumers need not know about inverse time.
    double feed = 0.0;
    bool inverseTime = false; ///< programmed in G93
    /// G93 only: 1 / duration of this move in 1/min. For a G1 it is the block's F word; for
    /// the chords of an arc it is F * arc length / chord length, so the chords' durations
    /// add up to the block's 1/F minutes.
    double inverseTimeFeed = 0.0;
    double spindle = 0.0; ///< rpm, signed: + for M3 (clockwise), - for M4, 0 when off
    int tool = 0;         ///< tool in the spindle
    int line = 0;         ///< 1-based source line of the block
    double seconds = 0.0; ///< Dwell only: duration in seconds
};

/// Interpreter settings. Plain struct, defaults as written.
struct InterpretParams {
    /// Largest distance between a linearised arc chord and the true arc (sagitta), mm. The
    /// chord count of an arc of radius r and sweep phi is ceil(phi / (2 acos(1 - tol / r))).
    double arcTolerance = 0.001;
    /// Initial G54..G59 origins in machine coordinates (mm, degrees); G10 may change them
    /// (the changed ones are in InterpretResult::finalState).
    std::array<Vec4, 6> workOffsets{};
    Vec4 home;          ///< G28 position, machine coordinates (LinuxCNC parameters 5161-5164)
    Vec4 secondHome;    ///< G30 position, machine coordinates (parameters 5181-5184)
    Vec4 startPosition; ///< machine position before the first block
    /// Skip blocks starting with '/' (the operator's block delete switch). Off by default, as
    /// in LinuxCNC's user interfaces: deletable blocks run.
    bool skipDeletedBlocks = false;
    /// A program pause (M0, M1) after a T word that no M6 followed is a manual tool change:
    /// the selected tool goes into the spindle (a ToolChange event, then the Pause). Posts for
    /// controllers without M6 write "T<n> M0" (post.hpp); verification sets this.
    bool manualToolChangeAtPause = false;
    /// When set, the interpretation starts from this state (to chain the programs of one
    /// job); `workOffsets` and `startPosition` above are then ignored. `ended` is cleared.
    std::optional<MachineState> initialState;
};

/// The table of the scalar settings (CLI flags, project files).
const core::ParamTable<InterpretParams>& interpretParamTable();

struct InterpretResult {
    std::vector<Move> moves;
    /// The parse errors and the interpreter's, sorted by line then column.
    std::vector<ParseDiagnostic> errors;
    MachineState finalState;
};

/// Executes `program` (see the top of this file). Reports progress as fraction of blocks
/// done ("interpreting") when `progress` is given; a cancel there throws core::Cancelled.
/// Precondition: params.arcTolerance > 0 (otherwise throws core::InputError).
InterpretResult interpret(const ParseResult& program, const InterpretParams& params,
                          core::Progress* progress = nullptr);

/// Number of chords for an arc of radius `radius` (mm, > 0) sweeping `sweep` radians (> 0)
/// with chord error at most `tolerance` (mm, > 0): the smallest n with
/// radius * (1 - cos(sweep / (2 n))) <= tolerance (sagitta of a chord), at least 1.
int arcSegmentCount(double radius, double sweep, double tolerance);

} // namespace fresa::gcode
