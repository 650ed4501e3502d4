// Fresa — run-time estimate: chunked look-ahead planner with junction deviation and trapezoidal profiles.
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/gcode/time_estimate.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/progress.hpp"
#include "fresa/gcode/program.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <string>

namespace fresa::gcode {

namespace {

constexpr double kInfinity = std::numeric_limits<double>::infinity();

/// Blocks planned per chunk before the committed prefix is written out. Any value gives the
/// same result (see Planner::commit); this one keeps the working set in the L2 cache.
constexpr std::size_t kChunkBlocks = 4096;
/// Moves between two progress reports.
constexpr std::size_t kProgressMoves = 65536;
/// |cos theta| within this of 1 counts as a straight line (unlimited junction speed) or as a
/// reversal (stop). It only avoids dividing by ~0: at these angles the formula's value is
/// already far above any nominal speed, or far below any useful one.
constexpr double kStraightEpsilon = 1e-12;

std::string numberText(double v)
{
    return core::formatNumber(v);
}

std::string whereText(std::size_t index, const Move& m)
{
    return "time estimate: move " + std::to_string(index) + " (" + moveKindName(m.kind) + ", line " +
           std::to_string(m.line) + ")";
}

/// Largest scalar s with s * |u_i| <= limit_i on every axis (u a unit vector).
double limitAlong(const std::array<double, 4>& limit, const std::array<double, 4>& u)
{
    double s = kInfinity;
    for (int i = 0; i < 4; ++i)
        if (u[i] != 0.0) s = std::min(s, limit[i] / std::fabs(u[i]));
    return s;
}

/// Seconds to run `length` starting at sqrt(entrySq), ending at sqrt(exitSq), cruising at most
/// at `nominal`, accelerating and decelerating at `accel`. Preconditions (ensured by the
/// passes): entry, exit <= nominal and |entrySq - exitSq| <= 2 accel length (up to rounding).
double profileSeconds(double length, double accel, double nominal, double entrySq, double exitSq)
{
    const double entry = std::sqrt(entrySq);
    const double exit = std::sqrt(exitSq);
    const double nominalSq = nominal * nominal;
    const double accelDistance = (nominalSq - entrySq) / (2.0 * accel);
    const double decelDistance = (nominalSq - exitSq) / (2.0 * accel);
    if (accelDistance + decelDistance <= length) // trapezoid: reaches the nominal speed
        return (nominal - entry) / accel + (nominal - exit) / accel +
               (length - accelDistance - decelDistance) / nominal;
    // Triangle: the peak where the acceleration and deceleration ramps meet,
    // v_p^2 - v_in^2 + v_p^2 - v_out^2 = 2 a L.
    const double peak = std::max({std::sqrt(0.5 * (2.0 * accel * length + entrySq + exitSq)), entry, exit});
    return (peak - entry) / accel + (peak - exit) / accel;
}

struct PlanBlock {
    std::size_t move = 0; ///< index of the input move
    double length = 0.0;  ///< 4-D length, mm (deg)
    double accel = 0.0;   ///< along the block, mm/s^2
    double nominal = 0.0; ///< cruise speed, mm/s
    double maxEntrySq =
        0.0; ///< junction limit on the entry speed squared; for the first pending block, its final entry
    double backwardSq = 0.0; ///< backward pass: largest entry from which the block can still slow down in time
};

/// Plans the blocks between two stops, in chunks. Blocks are pushed in order; the time of
/// each committed block goes to `moveSeconds[block.move]`.
class Planner {
public:
    explicit Planner(std::vector<double>& moveSeconds) : moveSeconds_(moveSeconds) {}

    /// Appends a block with unit direction `u`; computes its junction with the previous block.
    void push(PlanBlock block, const std::array<double, 4>& u, const MotionLimits& limits)
    {
        if (!havePrevious_) {
            block.maxEntrySq = 0.0;
        } else {
            // grbl: cos theta = -(u_in . u_out), theta between the reversed incoming and the
            // outgoing direction.
            double cosTheta = 0.0;
            for (int i = 0; i < 4; ++i) cosTheta -= previousUnit_[i] * u[i];
            double junctionSq;
            if (cosTheta <= -1.0 + kStraightEpsilon) {
                junctionSq = kInfinity;
            } else if (cosTheta >= 1.0 - kStraightEpsilon) {
                junctionSq = 0.0;
            } else {
                std::array<double, 4> j{};
                double norm = 0.0;
                for (int i = 0; i < 4; ++i) {
                    j[i] = u[i] - previousUnit_[i];
                    norm += j[i] * j[i];
                }
                norm = std::sqrt(norm);
                for (int i = 0; i < 4; ++i) j[i] /= norm;
                const double junctionAccel = limitAlong(limits.maxAccel, j);
                const double sinHalf = std::sqrt(0.5 * (1.0 - cosTheta)); // half-angle identity
                junctionSq = junctionAccel * limits.junctionDeviation * sinHalf / (1.0 - sinHalf);
            }
            const double nominalSq = std::min(previousNominal_, block.nominal);
            block.maxEntrySq = std::min(junctionSq, nominalSq * nominalSq);
        }
        previousUnit_ = u;
        previousNominal_ = block.nominal;
        havePrevious_ = true;
        pending_.push_back(block);
        if (pending_.size() >= flushAt_) commit(false);
    }

    /// The machine stops here: plans and commits every pending block, ending at speed 0.
    void stop()
    {
        commit(true);
        havePrevious_ = false;
    }

private:
    // Backward pass over the pending blocks assuming a stop after the last one, forward pass
    // from the first one's fixed entry. With `all`, every block is committed (the stop is
    // real). Otherwise only the prefix before the last block k whose backward limit equals its
    // junction limit: the backward limit is a min(junction limit, decreasing function of the
    // exit) and the assumed exit 0 is the lowest possible, so more blocks after the chunk can
    // only raise the second term and block k's limit stays its junction limit, bit for bit.
    // The entries before k depend only on that, so the committed times are final.
    void commit(bool all)
    {
        const std::size_t n = pending_.size();
        if (n == 0) return;
        double exitSq = 0.0;
        for (std::size_t k = n; k-- > 0;) {
            PlanBlock& b = pending_[k];
            b.backwardSq = std::min(b.maxEntrySq, exitSq + 2.0 * b.accel * b.length);
            exitSq = b.backwardSq;
        }
        std::size_t end = n;
        if (!all) {
            end = 0;
            for (std::size_t k = n; k-- > 1;) {
                if (pending_[k].backwardSq == pending_[k].maxEntrySq) {
                    end = k;
                    break;
                }
            }
            if (end == 0) { // nothing final yet: look further ahead before trying again
                flushAt_ = 2 * n;
                return;
            }
        }
        double entrySq = pending_[0].backwardSq; // == maxEntrySq, the fixed entry
        for (std::size_t k = 0; k < end; ++k) {
            const PlanBlock& b = pending_[k];
            const double reachableSq = entrySq + 2.0 * b.accel * b.length;
            const double nextSq = k + 1 < n ? std::min(pending_[k + 1].backwardSq, reachableSq) : 0.0;
            moveSeconds_[b.move] = profileSeconds(b.length, b.accel, b.nominal, entrySq, nextSq);
            entrySq = nextSq;
        }
        if (end == n) {
            pending_.clear();
        } else {
            pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(end));
            pending_[0].maxEntrySq = entrySq;
        }
        flushAt_ = std::max(kChunkBlocks, 2 * pending_.size());
    }

    std::vector<double>& moveSeconds_;
    std::vector<PlanBlock> pending_;
    std::size_t flushAt_ = kChunkBlocks;
    bool havePrevious_ = false;
    std::array<double, 4> previousUnit_{};
    double previousNominal_ = 0.0;
};

bool isMotion(Move::Kind kind)
{
    return kind == Move::Rapid || kind == Move::Home || kind == Move::Feed || kind == Move::ArcFeed;
}

bool isFinite(const Vec4& v)
{
    return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z) && std::isfinite(v.a);
}

} // namespace

const core::ParamTable<MotionLimits>& motionLimitsParamTable()
{
    static const core::ParamTable<MotionLimits> table{
        {"junction-deviation", &MotionLimits::junctionDeviation, "mm", 0.0, 10.0,
         "cornering parameter of the time estimate (grbl's $11): 0 stops at every corner"},
        {"tool-change-time", &MotionLimits::toolChangeSeconds, "s", 0.0, 86400.0,
         "operator time per tool change or M0 pause, reported apart from the run time"},
        {"spin-up-time", &MotionLimits::spindleSpinUpSeconds, "s", 0.0, 3600.0,
         "time for the spindle to reach speed after each start"}};
    return table;
}

void validateMotionLimits(const MotionLimits& limits)
{
    static const char* const axisNames[4] = {"X", "Y", "Z", "A"};
    for (int i = 0; i < 4; ++i) {
        const double rate = limits.maxRate[static_cast<std::size_t>(i)];
        const double accel = limits.maxAccel[static_cast<std::size_t>(i)];
        if (!(rate > 0.0) || !std::isfinite(rate))
            throw core::UsageError(std::string("time estimate: the maximum rate of axis ") + axisNames[i] +
                                   " must be positive and finite (" + (i == 3 ? "deg" : "mm") + "/min), got " +
                                   numberText(rate));
        if (!(accel > 0.0) || !std::isfinite(accel))
            throw core::UsageError(std::string("time estimate: the maximum acceleration of axis ") + axisNames[i] +
                                   " must be positive and finite (" + (i == 3 ? "deg" : "mm") + "/s^2), got " +
                                   numberText(accel));
    }
    motionLimitsParamTable().validate(limits, "time estimate");
}

TimeEstimate estimateTime(std::span<const Move> moves, const MotionLimits& limits, core::Progress* progress)
{
    validateMotionLimits(limits);
    if (progress) progress->report(0.0, "time estimate");

    TimeEstimate result;
    result.moveSeconds.assign(moves.size(), 0.0);
    std::array<double, 4> ratePerSecond{};
    for (std::size_t i = 0; i < 4; ++i) ratePerSecond[i] = limits.maxRate[i] / 60.0;

    Planner planner(result.moveSeconds);
    double previousSpindle = 0.0; // the machine is assumed to start with the spindle off
    bool inOperatorStop = false;
    double naive = 0.0, dwell = 0.0;

    for (std::size_t index = 0; index < moves.size(); ++index) {
        const Move& m = moves[index];
        if (progress && index % kProgressMoves == 0 && index > 0)
            progress->report(static_cast<double>(index) / static_cast<double>(moves.size()), "time estimate");

        if (isMotion(m.kind)) {
            if (!isFinite(m.start) || !isFinite(m.end))
                throw core::InputError(whereText(index, m) + ": non-finite coordinates");
            std::array<double, 4> u{};
            double lengthSq = 0.0;
            for (int i = 0; i < 4; ++i) {
                u[static_cast<std::size_t>(i)] = m.end[i] - m.start[i];
                lengthSq += u[static_cast<std::size_t>(i)] * u[static_cast<std::size_t>(i)];
            }
            const double xyzLength = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
            const double length = std::sqrt(lengthSq);
            const bool rapid = m.kind == Move::Rapid || m.kind == Move::Home;
            // Programmed speed along the 4-D path (mm/s) and the naive duration (s).
            double programmed = kInfinity;
            double naiveSeconds = 0.0;
            if (!rapid) {
                if (m.inverseTime) {
                    if (!(m.inverseTimeFeed > 0.0) || !std::isfinite(m.inverseTimeFeed))
                        throw core::InputError(whereText(index, m) + ": inverse time feed must be positive, got " +
                                               numberText(m.inverseTimeFeed));
                    naiveSeconds = 60.0 / m.inverseTimeFeed;
                } else {
                    if (!(m.feed > 0.0) || !std::isfinite(m.feed))
                        throw core::InputError(whereText(index, m) + ": feed rate must be positive, got " +
                                               numberText(m.feed));
                    // LinuxCNC's convention: F along the XYZ path, deg/min when only A moves.
                    const double feedPath = xyzLength > 0.0 ? xyzLength : std::fabs(u[3]);
                    naiveSeconds = 60.0 * feedPath / m.feed;
                }
                programmed = length / naiveSeconds;
            }
            if (length == 0.0) continue; // no motion, no block: does not stop the machine
            inOperatorStop = false;
            for (double& c : u) c /= length;
            PlanBlock block;
            block.move = index;
            block.length = length;
            block.accel = limitAlong(limits.maxAccel, u);
            block.nominal = std::min(programmed, limitAlong(ratePerSecond, u));
            if (rapid) naiveSeconds = length / block.nominal;
            naive += naiveSeconds;
            planner.push(block, u, limits);
        } else {
            planner.stop();
            switch (m.kind) {
            case Move::Dwell:
                if (!(m.seconds >= 0.0) || !std::isfinite(m.seconds))
                    throw core::InputError(whereText(index, m) + ": dwell must be a non-negative time, got " +
                                           numberText(m.seconds));
                result.moveSeconds[index] = m.seconds;
                dwell += m.seconds;
                inOperatorStop = false;
                break;
            case Move::ToolChange:
            case Move::Pause:
                if (m.kind == Move::ToolChange) ++result.toolChanges;
                if (!inOperatorStop) ++result.pauses;
                inOperatorStop = true;
                break;
            case Move::SpindleOn:
                if (m.spindle != 0.0 && (previousSpindle == 0.0 || (previousSpindle > 0.0) != (m.spindle > 0.0))) {
                    ++result.spindleStarts;
                    result.moveSeconds[index] = limits.spindleSpinUpSeconds;
                }
                break;
            default:
                break;
            }
        }
        previousSpindle = m.spindle;
    }
    planner.stop();

    for (std::size_t index = 0; index < moves.size(); ++index) {
        const Move::Kind kind = moves[index].kind;
        const double t = result.moveSeconds[index];
        if (kind == Move::Feed || kind == Move::ArcFeed)
            result.cuttingSeconds += t;
        else if (kind == Move::Rapid || kind == Move::Home)
            result.rapidSeconds += t;
    }
    result.dwellSeconds = dwell;
    result.spinUpSeconds = result.spindleStarts * limits.spindleSpinUpSeconds;
    result.totalSeconds = result.cuttingSeconds + result.rapidSeconds + result.dwellSeconds + result.spinUpSeconds;
    result.operatorSeconds = result.pauses * limits.toolChangeSeconds;
    result.naiveSeconds = naive + dwell;
    if (progress) progress->report(1.0, "time estimate");
    return result;
}

} // namespace fresa::gcode
