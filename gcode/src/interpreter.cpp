// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/gcode/interpreter.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/progress.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>

namespace fresa::gcode {

const core::ParamTable<InterpretParams>& interpretParamTable()
{
    static const core::ParamTable<InterpretParams> table{
        {"arc-tolerance", &InterpretParams::arcTolerance, "mm", 1e-6, 10.0,
         "largest distance between a linearised arc chord and the arc"},
        {"skip-deleted-blocks", &InterpretParams::skipDeletedBlocks,
         "skip blocks that start with '/' (block delete switch on)"},
    };
    return table;
}

int arcSegmentCount(double radius, double sweep, double tolerance)
{
    if (!(radius > 0.0) || !(sweep > 0.0) || !(tolerance > 0.0)) return 1;
    // Sagitta of a chord subtending angle theta: s = r (1 - cos(theta / 2)). The largest
    // theta with s <= tol is 2 acos(1 - tol / r); beyond tol >= 2r any chord qualifies.
    const double c = 1.0 - tolerance / radius;
    if (c <= -1.0) return 1;
    const double maxAngle = 2.0 * std::acos(c);
    const double n = std::ceil(sweep / maxAngle);
    if (!(n < 1e7)) return 10000000; // a 10 m radius at 1 nm tolerance: cap, never loop forever
    return std::max(1, static_cast<int>(n));
}

namespace {

constexpr double kMmPerInch = 25.4;
constexpr double kPi = 3.14159265358979323846;
constexpr double kTwoPi = 2.0 * kPi;
// Arc end radius tolerance (the brief's and close to LinuxCNC's): the end point may be off
// the start radius by 0.002 mm or by 0.1 % of the radius, whichever is larger.
constexpr double kArcRadiusAbsTol = 0.002;
constexpr double kArcRadiusRelTol = 0.001;
// Plane points closer than this (mm) are the same point (full circle test).
constexpr double kSamePoint = 1e-9;

// Modal groups of G codes (LinuxCNC numbering where it has one).
enum GGroup {
    GNonModal = 0, // G4 G10 G28 G30 G53
    GMotion,       // G0 G1 G2 G3 G80
    GPlane,        // G17 G18 G19
    GDistance,     // G90 G91
    GArcDistance,  // G90.1 G91.1
    GFeedMode,     // G93 G94
    GUnits,        // G20 G21
    GCutterComp,   // G40
    GToolLength,   // G49
    GCoordSystem,  // G54..G59
    GPathControl,  // G61 G61.1 G64
    GGroupCount
};

enum MGroup { MStop = 0, MToolChange, MSpindle, MCoolant, MGroupCount };

// G codes as ten times their number (G90.1 -> 901).
int gGroup(int code)
{
    switch (code) {
    case 40:
    case 100:
    case 280:
    case 300:
    case 530:
        return GNonModal;
    case 0:
    case 10:
    case 20:
    case 30:
    case 800:
        return GMotion;
    case 170:
    case 180:
    case 190:
        return GPlane;
    case 900:
    case 910:
        return GDistance;
    case 901:
    case 911:
        return GArcDistance;
    case 930:
    case 940:
        return GFeedMode;
    case 200:
    case 210:
        return GUnits;
    case 400:
        return GCutterComp;
    case 490:
        return GToolLength;
    case 540:
    case 550:
    case 560:
    case 570:
    case 580:
    case 590:
        return GCoordSystem;
    case 610:
    case 611:
    case 640:
        return GPathControl;
    default:
        return -1;
    }
}

// G codes LinuxCNC knows that Fresa does not execute (a clearer message than "unknown").
bool knownUnsupportedG(int code)
{
    switch (code) {
    case 50:
    case 51:
    case 52:
    case 70:
    case 80:
    case 171:
    case 181:
    case 191:
    case 281:
    case 301:
    case 330:
    case 331:
    case 382:
    case 383:
    case 384:
    case 385:
    case 410:
    case 411:
    case 420:
    case 421:
    case 430:
    case 431:
    case 432:
    case 520:
    case 591:
    case 592:
    case 593:
    case 730:
    case 740:
    case 760:
    case 810:
    case 820:
    case 830:
    case 840:
    case 850:
    case 860:
    case 870:
    case 880:
    case 890:
    case 920:
    case 921:
    case 922:
    case 923:
    case 950:
    case 960:
    case 970:
    case 980:
    case 990:
        return true;
    default:
        return false;
    }
}

int mGroup(int code)
{
    switch (code) {
    case 0:
    case 1:
    case 2:
    case 30:
        return MStop;
    case 6:
        return MToolChange;
    case 3:
    case 4:
    case 5:
        return MSpindle;
    case 7:
    case 8:
    case 9:
        return MCoolant;
    default:
        return -1;
    }
}

std::string gName(int code)
{
    char buf[24];
    if (code % 10)
        std::snprintf(buf, sizeof buf, "G%d.%d", code / 10, code % 10);
    else
        std::snprintf(buf, sizeof buf, "G%d", code / 10);
    return buf;
}

std::string numberText(double v)
{
    // Short and exact enough for messages.
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.6g", v);
    return buf;
}

// A fault in the block being executed: reported, and the block is rolled back.
struct BlockFault {
    int column;
    std::string message;
};

[[noreturn]] void fault(int column, std::string message)
{
    throw BlockFault{column, std::move(message)};
}

// The words of one block, decoded and checked for repetition and modal group conflicts.
struct Decoded {
    std::array<int, GGroupCount> g;
    std::array<int, GGroupCount> gColumn{};
    std::array<int, MGroupCount> m;
    std::array<int, MGroupCount> mColumn{};
    std::array<double, 26> value{};
    std::array<int, 26> column{}; // 0: letter absent

    Decoded()
    {
        g.fill(-1);
        m.fill(-1);
    }
    bool has(char letter) const { return column[letter - 'A'] != 0; }
    double operator[](char letter) const { return value[letter - 'A']; }
    int col(char letter) const { return column[letter - 'A']; }
};

Decoded decode(const Block& block)
{
    Decoded d;
    for (const Word& w : block.words) {
        if (w.letter < 'A' || w.letter > 'Z' || w.letter == 'N')
            fault(w.column, "invalid word letter in a block (expected 'A'..'Z' without 'N')");
        if (!std::isfinite(w.value)) fault(w.column, std::string("word ") + w.letter + ": value is not finite");
        if (w.letter == 'G') {
            const double tenfold = w.value * 10.0;
            const double rounded = std::nearbyint(tenfold);
            const int code = static_cast<int>(rounded);
            const int group =
                (w.value >= 0 && std::fabs(tenfold - rounded) < 1e-6 && rounded < 10000) ? gGroup(code) : -1;
            if (group < 0) {
                if (w.value >= 0 && std::fabs(tenfold - rounded) < 1e-6 && rounded < 10000 && knownUnsupportedG(code))
                    fault(w.column, gName(code) + " is not supported by Fresa's interpreter");
                fault(w.column, "unknown G code G" + numberText(w.value));
            }
            if (d.g[group] >= 0)
                fault(w.column,
                      "two G codes of the same modal group in one block: " + gName(d.g[group]) + " and " + gName(code));
            d.g[group] = code;
            d.gColumn[group] = w.column;
        } else if (w.letter == 'M') {
            const double rounded = std::nearbyint(w.value);
            const int group =
                (w.value >= 0 && w.value == rounded && rounded < 1000) ? mGroup(static_cast<int>(rounded)) : -1;
            if (group < 0) fault(w.column, "unknown or unsupported M code M" + numberText(w.value));
            if (d.m[group] >= 0)
                fault(w.column, "two M codes of the same modal group in one block: M" + std::to_string(d.m[group]) +
                                    " and M" + std::to_string(static_cast<int>(rounded)));
            d.m[group] = static_cast<int>(rounded);
            d.mColumn[group] = w.column;
        } else {
            const int k = w.letter - 'A';
            if (d.column[k] != 0) fault(w.column, std::string("word ") + w.letter + " appears twice in the block");
            d.value[k] = w.value;
            d.column[k] = w.column;
        }
    }
    return d;
}

// Plane axes (indices into Vec4): first, second (the arc is counter-clockwise from the first
// towards the second, seen from +normal) and normal.
struct PlaneAxes {
    int u, v, n;
};
PlaneAxes planeAxes(Plane p)
{
    switch (p) {
    case Plane::XY:
        return {0, 1, 2};
    case Plane::XZ:
        return {2, 0, 1}; // Z x X = +Y
    case Plane::YZ:
        return {1, 2, 0}; // Y x Z = +X
    }
    return {0, 1, 2};
}
const char* planeName(Plane p)
{
    return p == Plane::XY ? "XY (G17)" : p == Plane::XZ ? "XZ (G18)" : "YZ (G19)";
}

constexpr char kAxisLetters[4] = {'X', 'Y', 'Z', 'A'};
constexpr char kOffsetLetters[3] = {'I', 'J', 'K'};

double xyzLength(const Vec4& a, const Vec4& b)
{
    const double dx = b.x - a.x, dy = b.y - a.y, dz = b.z - a.z;
    return std::sqrt(dx * dx + dy * dy + dz * dz);
}

class Interpreter {
public:
    Interpreter(const InterpretParams& params, std::vector<Move>& moves) : params_(params), moves_(moves) {}

    // Executes one block on `s` (a copy of the state), appending to moves_. Throws BlockFault.
    void execute(const Block& block, MachineState& s)
    {
        line_ = block.line;
        const Decoded d = decode(block);
        checkWords(d, s);

        // 3. feed mode. LinuxCNC zeroes the feed on G94, so F must follow it.
        if (d.g[GFeedMode] == 930) s.feedMode = FeedMode::InverseTime;
        if (d.g[GFeedMode] == 940) {
            s.feedMode = FeedMode::UnitsPerMinute;
            s.feed = 0.0;
        }
        // 4. feed, read in the units in effect before this block's G20/G21 (as LinuxCNC).
        if (d.has('F')) {
            if (d['F'] < 0) fault(d.col('F'), "negative feed rate F" + numberText(d['F']));
            if (s.feedMode == FeedMode::InverseTime)
                s.inverseTimeFeed = d['F'];
            else
                s.feed = d['F'] * unitScale(s);
        }
        // 5. spindle speed, 6. tool select.
        bool speedChanged = false;
        if (d.has('S')) {
            if (d['S'] < 0) fault(d.col('S'), "negative spindle speed S" + numberText(d['S']));
            speedChanged = d['S'] != s.spindleSpeed;
            s.spindleSpeed = d['S'];
        }
        if (d.has('T')) {
            const double t = d['T'];
            if (t < 0 || t != std::floor(t) || t > 1e6)
                fault(d.col('T'), "tool number T" + numberText(t) + " must be a non-negative whole number");
            s.selectedTool = static_cast<int>(t);
        }
        // 8. tool change.
        if (d.m[MToolChange] == 6) {
            s.tool = s.selectedTool;
            emit(Move::ToolChange, s, s.position, s.position);
        }
        // 9. spindle on/off.
        if (d.m[MSpindle] == 3 || d.m[MSpindle] == 4) {
            s.spindle = d.m[MSpindle] == 3 ? SpindleDirection::Clockwise : SpindleDirection::CounterClockwise;
            emit(Move::SpindleOn, s, s.position, s.position);
        } else if (d.m[MSpindle] == 5) {
            s.spindle = SpindleDirection::Off;
            emit(Move::SpindleOff, s, s.position, s.position);
        } else if (speedChanged && s.spindle != SpindleDirection::Off) {
            emit(Move::SpindleOn, s, s.position, s.position);
        }
        // 11. coolant (M7 M8 M9): accepted, no state.
        // 14. dwell.
        if (d.g[GNonModal] == 40) {
            if (!d.has('P')) fault(d.gColumn[GNonModal], "G4 dwell needs a P word (seconds)");
            if (d['P'] < 0) fault(d.col('P'), "G4 dwell time P" + numberText(d['P']) + " is negative");
            Move& m = emit(Move::Dwell, s, s.position, s.position);
            m.seconds = d['P'];
        }
        // 15. plane, 16. units.
        if (d.g[GPlane] >= 0) s.plane = d.g[GPlane] == 170 ? Plane::XY : d.g[GPlane] == 180 ? Plane::XZ : Plane::YZ;
        if (d.g[GUnits] >= 0) s.units = d.g[GUnits] == 200 ? Units::Inches : Units::Millimetres;
        // 17, 18: G40 G49 are the only compensation state: nothing to do.
        // 19. coordinate system.
        if (d.g[GCoordSystem] >= 0) s.wcs = (d.g[GCoordSystem] - 540) / 10;
        // 20. path control: trajectory planning only. 21. distance modes.
        if (d.g[GDistance] >= 0)
            s.distanceMode = d.g[GDistance] == 900 ? DistanceMode::Absolute : DistanceMode::Incremental;
        if (d.g[GArcDistance] >= 0)
            s.arcDistanceMode = d.g[GArcDistance] == 901 ? DistanceMode::Absolute : DistanceMode::Incremental;
        // 23. G10, G28, G30.
        if (d.g[GNonModal] == 100) setWorkOffset(d, s);
        if (d.g[GNonModal] == 280 || d.g[GNonModal] == 300) goHome(d, s, d.g[GNonModal] == 280);
        // 24. motion.
        if (d.g[GMotion] == 800)
            s.motion = MotionMode::None;
        else if (d.g[GMotion] >= 0)
            s.motion = motionOf(d.g[GMotion]);
        if (motionThisBlock(d)) {
            switch (s.motion) {
            case MotionMode::Rapid:
                straight(d, s, true);
                break;
            case MotionMode::Linear:
                straight(d, s, false);
                break;
            case MotionMode::ArcCW:
                arc(d, s, false);
                break;
            case MotionMode::ArcCCW:
                arc(d, s, true);
                break;
            case MotionMode::None:
                break; // excluded by checkWords
            }
        }
        // 25. stop.
        if (d.m[MStop] == 0 || d.m[MStop] == 1) {
            if (params_.manualToolChangeAtPause && s.selectedTool != s.tool) {
                s.tool = s.selectedTool;
                emit(Move::ToolChange, s, s.position, s.position);
            }
            emit(Move::Pause, s, s.position, s.position);
        }
        if (d.m[MStop] == 2 || d.m[MStop] == 30) {
            // LinuxCNC's M2/M30 reset: G54 G17 G90 G94 M5, motion mode G1.
            s.wcs = 0;
            s.plane = Plane::XY;
            s.distanceMode = DistanceMode::Absolute;
            s.feedMode = FeedMode::UnitsPerMinute;
            s.spindle = SpindleDirection::Off;
            s.motion = MotionMode::Linear;
            emit(Move::End, s, s.position, s.position);
            s.ended = true;
        }
    }

private:
    static double unitScale(const MachineState& s) { return s.units == Units::Inches ? kMmPerInch : 1.0; }

    static MotionMode motionOf(int code)
    {
        switch (code) {
        case 0:
            return MotionMode::Rapid;
        case 10:
            return MotionMode::Linear;
        case 20:
            return MotionMode::ArcCW;
        case 30:
            return MotionMode::ArcCCW;
        default:
            return MotionMode::None;
        }
    }

    static bool hasAxisWords(const Decoded& d) { return d.has('X') || d.has('Y') || d.has('Z') || d.has('A'); }
    static int firstAxisColumn(const Decoded& d)
    {
        for (char c : kAxisLetters)
            if (d.has(c)) return d.col(c);
        return 0;
    }
    static bool axisConsumer(const Decoded& d)
    {
        return d.g[GNonModal] == 100 || d.g[GNonModal] == 280 || d.g[GNonModal] == 300;
    }
    // Does the block execute the (new or modal) motion mode? As LinuxCNC: an explicit
    // G0..G3 always does; otherwise axis words do, unless G10/G28/G30 takes them.
    static bool motionThisBlock(const Decoded& d)
    {
        if (axisConsumer(d)) return false;
        if (d.g[GMotion] >= 0 && d.g[GMotion] != 800) return true;
        return hasAxisWords(d);
    }

    // Static checks that need the state before the block but no execution.
    void checkWords(const Decoded& d, const MachineState& s) const
    {
        for (char c : {'B', 'C', 'U', 'V', 'W'})
            if (d.has(c))
                fault(d.col(c), std::string("axis ") + c + " is not supported (Fresa's machines have X Y Z and A)");
        for (char c : {'D', 'H'})
            if (d.has(c))
                fault(d.col(c),
                      std::string("word ") + c + " is not used: cutter and tool length compensation are not supported");

        const int nonModal = d.g[GNonModal];
        const bool consumer = axisConsumer(d);
        if (consumer && d.g[GMotion] >= 0 && d.g[GMotion] != 800 && hasAxisWords(d))
            fault(d.gColumn[GMotion], "two G codes that both use the axis words in one block: " + gName(d.g[GMotion]) +
                                          " and " + gName(nonModal));
        if (d.g[GMotion] == 800 && hasAxisWords(d) && !consumer)
            fault(firstAxisColumn(d), "axis words with G80 (motion cancelled)");

        MotionMode motion = s.motion;
        if (d.g[GMotion] >= 0) motion = motionOf(d.g[GMotion]);
        const bool moving = motionThisBlock(d);
        if (moving && motion == MotionMode::None)
            fault(firstAxisColumn(d), "axis words with no motion mode in effect: program G0, G1, G2 or G3 first");
        const bool arcMove = moving && (motion == MotionMode::ArcCW || motion == MotionMode::ArcCCW);

        for (char c : {'I', 'J', 'K', 'R'})
            if (d.has(c) && !arcMove) fault(d.col(c), std::string("word ") + c + " with no G2 or G3 arc to use it");
        if (d.has('P') && !(nonModal == 40 || nonModal == 100 || arcMove || d.g[GPathControl] == 640))
            fault(d.col('P'), "word P with no G4, G10, G2/G3 or G64 to use it");
        if (d.has('L') && nonModal != 100) fault(d.col('L'), "word L with no G10 to use it");
        if (d.has('Q') && d.g[GPathControl] != 640) fault(d.col('Q'), "word Q with no G64 to use it");

        if (nonModal == 530) {
            if (!(moving && (motion == MotionMode::Rapid || motion == MotionMode::Linear)))
                fault(d.gColumn[GNonModal], "G53 (machine coordinates) needs a G0 or G1 move in the block");
            const DistanceMode dm = d.g[GDistance] >= 0
                                        ? (d.g[GDistance] == 900 ? DistanceMode::Absolute : DistanceMode::Incremental)
                                        : s.distanceMode;
            if (dm == DistanceMode::Incremental)
                fault(d.gColumn[GNonModal], "G53 cannot be used in incremental distance mode (G91)");
        }
    }

    Move& emit(Move::Kind kind, const MachineState& s, const Vec4& start, const Vec4& end)
    {
        Move m;
        m.kind = kind;
        m.start = start;
        m.end = end;
        m.feed = s.feed;
        m.inverseTime = false;
        m.spindle = s.spindle == SpindleDirection::Off         ? 0.0
                    : s.spindle == SpindleDirection::Clockwise ? s.spindleSpeed
                                                               : -s.spindleSpeed;
        m.tool = s.tool;
        m.line = line_;
        moves_.push_back(m);
        return moves_.back();
    }

    // The end point named by the block's axis words (program units and offsets -> machine).
    Vec4 target(const Decoded& d, const MachineState& s, bool machineCoordinates) const
    {
        Vec4 t = s.position;
        const double scale = unitScale(s);
        const Vec4& origin = s.workOffsets[static_cast<std::size_t>(s.wcs)];
        for (int k = 0; k < 4; ++k) {
            const char c = kAxisLetters[k];
            if (!d.has(c)) continue;
            const double v = d[c] * (k < 3 ? scale : 1.0);
            if (machineCoordinates)
                t[k] = v;
            else if (s.distanceMode == DistanceMode::Incremental)
                t[k] = s.position[k] + v;
            else
                t[k] = v + origin[k];
        }
        return t;
    }

    void setWorkOffset(const Decoded& d, MachineState& s)
    {
        const int col = d.gColumn[GNonModal];
        if (!d.has('L')) fault(col, "G10 needs an L word (L2 or L20 are supported)");
        const double l = d['L'];
        if (l != 2 && l != 20) fault(d.col('L'), "G10 L" + numberText(l) + " is not supported (only L2 and L20)");
        if (!d.has('P')) fault(col, "G10 L" + numberText(l) + " needs a P word (P0 current, P1..P6 = G54..G59)");
        const double p = d['P'];
        if (p < 0 || p > 6 || p != std::floor(p))
            fault(d.col('P'), "G10 P" + numberText(p) + ": expected P0 (current) or P1..P6 (G54..G59)");
        if (d.has('R')) fault(d.col('R'), "G10 R (coordinate system rotation) is not supported");
        const int index = p == 0 ? s.wcs : static_cast<int>(p) - 1;
        Vec4& origin = s.workOffsets[static_cast<std::size_t>(index)];
        const double scale = unitScale(s);
        for (int k = 0; k < 4; ++k) {
            const char c = kAxisLetters[k];
            if (!d.has(c)) continue;
            const double v = d[c] * (k < 3 ? scale : 1.0);
            // L2: the origin itself; L20: the origin that makes the current position read v.
            origin[k] = l == 2 ? v : s.position[k] - v;
        }
    }

    void goHome(const Decoded& d, MachineState& s, bool first)
    {
        const Vec4& stored = first ? params_.home : params_.secondHome;
        Vec4 home = stored;
        if (hasAxisWords(d)) {
            // Rapid to the intermediate point, then only the named axes go home.
            const Vec4 via = target(d, s, false);
            if (!(via == s.position)) emit(Move::Rapid, s, s.position, via);
            s.position = via;
            home = via;
            for (int k = 0; k < 4; ++k)
                if (d.has(kAxisLetters[k])) home[k] = stored[k];
        }
        if (!(home == s.position)) emit(Move::Home, s, s.position, home);
        s.position = home;
    }

    void straight(const Decoded& d, MachineState& s, bool rapid)
    {
        const Vec4 end = target(d, s, d.g[GNonModal] == 530);
        const int col = d.gColumn[GMotion] ? d.gColumn[GMotion] : firstAxisColumn(d);
        if (!rapid) {
            if (s.feedMode == FeedMode::InverseTime) {
                if (!d.has('F')) fault(col, "G1 in inverse time mode (G93) needs an F word in the same block");
                if (!(s.inverseTimeFeed > 0)) fault(d.col('F'), "G1 with inverse time feed F0");
            } else if (!(s.feed > 0)) {
                fault(col, "G1 with zero feed rate: program F (after G94) before feed moves");
            }
        }
        if (end == s.position) return;
        Move& m = emit(rapid ? Move::Rapid : Move::Feed, s, s.position, end);
        if (!rapid && s.feedMode == FeedMode::InverseTime) {
            const double length = xyzLength(s.position, end);
            const double path = length > 0 ? length : std::fabs(end.a - s.position.a);
            m.inverseTime = true;
            m.inverseTimeFeed = s.inverseTimeFeed;
            m.feed = path * s.inverseTimeFeed;
        }
        s.position = end;
    }

    void arc(const Decoded& d, MachineState& s, bool ccw)
    {
        const char* name = ccw ? "G3" : "G2";
        const int col = d.gColumn[GMotion] ? d.gColumn[GMotion] : firstAxisColumn(d);
        if (s.feedMode == FeedMode::InverseTime) {
            if (!d.has('F'))
                fault(col, std::string(name) + " in inverse time mode (G93) needs an F word in the same block");
            if (!(s.inverseTimeFeed > 0)) fault(d.col('F'), std::string(name) + " with inverse time feed F0");
        } else if (!(s.feed > 0)) {
            fault(col, std::string(name) + " with zero feed rate: program F (after G94) before feed moves");
        }
        const PlaneAxes ax = planeAxes(s.plane);
        const char normalOffset = kOffsetLetters[ax.n];
        if (d.has(normalOffset))
            fault(d.col(normalOffset),
                  std::string("word ") + normalOffset + " given for an arc in the " + planeName(s.plane) + " plane");
        const char uOffset = kOffsetLetters[ax.u], vOffset = kOffsetLetters[ax.v];
        const bool centreForm = d.has(uOffset) || d.has(vOffset);
        const bool radiusForm = d.has('R');
        if (centreForm && radiusForm)
            fault(d.col('R'), std::string(name) + ": give either the centre (" + uOffset + " " + vOffset +
                                  ") or the radius R, not both");
        if (!centreForm && !radiusForm)
            fault(col, std::string(name) + " needs centre words " + uOffset + " " + vOffset + " or a radius R in the " +
                           planeName(s.plane) + " plane");

        int turns = 1;
        if (d.has('P')) {
            const double p = d['P'];
            if (p < 1 || p != std::floor(p) || p > 1000)
                fault(d.col('P'),
                      std::string(name) + " P" + numberText(p) + ": the number of turns must be a whole number >= 1");
            turns = static_cast<int>(p);
        }

        const Vec4 start = s.position;
        const Vec4 end = target(d, s, false);
        const double scale = unitScale(s);
        const double su = start[ax.u], sv = start[ax.v], eu = end[ax.u], ev = end[ax.v];
        double cu = 0.0, cv = 0.0;
        if (radiusForm) {
            const double r = d['R'] * scale;
            const double du = eu - su, dv = ev - sv;
            const double chord = std::hypot(du, dv);
            if (!d.has(kAxisLetters[ax.u]) && !d.has(kAxisLetters[ax.v]))
                fault(d.col('R'),
                      std::string(name) + " with R needs an end point in the " + planeName(s.plane) + " plane");
            if (chord < kSamePoint)
                fault(d.col('R'), std::string(name) + ": a full circle cannot be programmed with R; use centre words");
            const double half = chord / 2.0, absR = std::fabs(r);
            if (half > absR + std::max(kArcRadiusAbsTol, kArcRadiusRelTol * absR))
                fault(d.col('R'), std::string(name) + " R" + numberText(d['R']) +
                                      ": radius too small to reach the end point " + "(chord " + numberText(chord) +
                                      " mm)");
            // Centre on the chord's perpendicular bisector; counter-clockwise short arcs
            // (R > 0) have it on the left of the chord, clockwise ones on the right, and a
            // negative R (the long arc) swaps the side.
            const double h = std::sqrt(std::max(0.0, absR * absR - half * half));
            const double side = (ccw ? 1.0 : -1.0) * (r > 0 ? 1.0 : -1.0);
            cu = su + du / 2.0 - side * h * dv / chord;
            cv = sv + dv / 2.0 + side * h * du / chord;
        } else {
            const double i = d.has(uOffset) ? d[uOffset] * scale : 0.0;
            const double j = d.has(vOffset) ? d[vOffset] * scale : 0.0;
            if (s.arcDistanceMode == DistanceMode::Incremental) {
                cu = su + i;
                cv = sv + j;
            } else {
                const Vec4& origin = s.workOffsets[static_cast<std::size_t>(s.wcs)];
                cu = i + origin[ax.u];
                cv = j + origin[ax.v];
            }
        }
        const double r0 = std::hypot(su - cu, sv - cv);
        const double r1 = std::hypot(eu - cu, ev - cv);
        if (r0 < kSamePoint) fault(col, std::string(name) + ": the arc's centre is its start point (zero radius)");
        if (centreForm) {
            const double mismatch = std::fabs(r1 - r0);
            if (mismatch > kArcRadiusAbsTol && mismatch > kArcRadiusRelTol * r0)
                fault(col, std::string(name) + ": the end point is not on the arc: start radius " + numberText(r0) +
                               " mm, end radius " + numberText(r1) + " mm (difference " + numberText(mismatch) +
                               " mm)");
        }
        const double a0 = std::atan2(sv - cv, su - cu);
        const double a1 = std::atan2(ev - cv, eu - cu);
        double sweep;
        if (std::hypot(eu - su, ev - sv) < kSamePoint) {
            sweep = kTwoPi;
        } else {
            sweep = ccw ? a1 - a0 : a0 - a1;
            if (sweep <= 0) sweep += kTwoPi;
        }
        sweep += kTwoPi * (turns - 1);

        const int n = arcSegmentCount(std::max(r0, r1), sweep, params_.arcTolerance);
        const double direction = ccw ? 1.0 : -1.0;
        const std::size_t first = moves_.size();
        Vec4 previous = start;
        double pathLength = 0.0;
        for (int k = 1; k <= n; ++k) {
            Vec4 p = end;
            if (k < n) {
                // The radius goes linearly from r0 to r1 (a slight spiral within the
                // tolerance), the normal axis and A linearly: a helix when they move.
                const double t = static_cast<double>(k) / n;
                const double angle = a0 + direction * sweep * t;
                const double r = r0 + (r1 - r0) * t;
                p[ax.u] = cu + r * std::cos(angle);
                p[ax.v] = cv + r * std::sin(angle);
                p[ax.n] = start[ax.n] + (end[ax.n] - start[ax.n]) * t;
                p.a = start.a + (end.a - start.a) * t;
            }
            pathLength += xyzLength(previous, p);
            emit(Move::ArcFeed, s, previous, p);
            previous = p;
        }
        if (s.feedMode == FeedMode::InverseTime) {
            for (std::size_t k = first; k < moves_.size(); ++k) {
                Move& m = moves_[k];
                const double chord = xyzLength(m.start, m.end);
                m.inverseTime = true;
                m.feed = pathLength * s.inverseTimeFeed;
                m.inverseTimeFeed = chord > 0 ? s.inverseTimeFeed * pathLength / chord : s.inverseTimeFeed * n;
            }
        }
        s.position = end;
    }

    const InterpretParams& params_;
    std::vector<Move>& moves_;
    int line_ = 0;
};

} // namespace

InterpretResult interpret(const ParseResult& program, const InterpretParams& params, core::Progress* progress)
{
    if (!(params.arcTolerance > 0.0) || !std::isfinite(params.arcTolerance))
        throw core::InputError("G-code interpreter: the arc tolerance must be a positive length in mm, got " +
                               numberText(params.arcTolerance));
    InterpretResult result;
    MachineState state;
    if (params.initialState) {
        state = *params.initialState;
        state.ended = false;
    } else {
        state.workOffsets = params.workOffsets;
        state.position = params.startPosition;
    }
    result.errors = program.errors;
    result.moves.reserve(program.blocks.size());

    Interpreter interpreter(params, result.moves);
    const std::size_t count = program.blocks.size();
    constexpr std::size_t kReportEvery = 16384;
    if (progress) progress->report(0.0, "interpreting");
    for (std::size_t b = 0; b < count; ++b) {
        if (progress && b % kReportEvery == 0 && b > 0)
            progress->report(static_cast<double>(b) / static_cast<double>(count), "interpreting");
        const Block& block = program.blocks[b];
        if (block.blockDelete && params.skipDeletedBlocks) continue;
        MachineState next = state;
        const std::size_t rollback = result.moves.size();
        try {
            interpreter.execute(block, next);
        } catch (const BlockFault& f) {
            result.moves.resize(rollback);
            result.errors.push_back(ParseDiagnostic{block.line, f.column, f.message});
            continue;
        }
        state = next;
        if (state.ended) break;
    }
    if (progress) progress->report(1.0, "interpreting");
    std::stable_sort(result.errors.begin(), result.errors.end(),
                     [](const ParseDiagnostic& a, const ParseDiagnostic& b) {
                         return a.line != b.line ? a.line < b.line : a.column < b.column;
                     });
    result.finalState = state;
    return result;
}

} // namespace fresa::gcode
