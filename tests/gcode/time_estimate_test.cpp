// SPDX-License-Identifier: GPL-3.0-or-later
// Tests of the time estimate (time_estimate.hpp): closed-form profiles, axis limits, junctions, events.
#include "fresa/gcode/time_estimate.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/progress.hpp"
#include "fresa/gcode/interpreter.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

using namespace fresa::gcode;

namespace {

constexpr double kPi = 3.14159265358979323846;

MotionLimits limits(double rate = 6000.0, double accel = 100.0)
{
    MotionLimits l;
    l.maxRate = {rate, rate, rate, rate};
    l.maxAccel = {accel, accel, accel, accel};
    return l;
}

Move motion(Move::Kind kind, Vec4 start, Vec4 end, double feed = 0.0)
{
    Move m;
    m.kind = kind;
    m.start = start;
    m.end = end;
    m.feed = feed;
    return m;
}

Move feedTo(Vec4 start, Vec4 end, double feed)
{
    return motion(Move::Feed, start, end, feed);
}

Move event(Move::Kind kind, Vec4 at = {})
{
    Move m;
    m.kind = kind;
    m.start = at;
    m.end = at;
    return m;
}

/// Time of one isolated block of length L from rest to rest, cruise v, acceleration a.
double restToRest(double length, double speed, double accel)
{
    if (speed * speed / accel <= length) return length / speed + speed / accel;
    return 2.0 * std::sqrt(length / accel);
}

/// Trapezoid time with entry vi, exit ve (both reached, closed form written out).
double trapezoid(double length, double speed, double accel, double vi, double ve)
{
    const double up = (speed * speed - vi * vi) / (2.0 * accel);
    const double down = (speed * speed - ve * ve) / (2.0 * accel);
    return (speed - vi) / accel + (speed - ve) / accel + (length - up - down) / speed;
}

InterpretResult interpretOk(const std::string& text)
{
    auto r = interpret(parse(text, "time.ngc"), InterpretParams{});
    EXPECT_TRUE(r.errors.empty()) << (r.errors.empty() ? "" : r.errors[0].message);
    return r;
}

double sum(const std::vector<double>& v)
{
    return std::accumulate(v.begin(), v.end(), 0.0);
}

/// A small deterministic generator (tests do not depend on the standard library's distributions).
struct Lcg {
    std::uint64_t state;
    double next()
    {
        state = state * 6364136223846793005ULL + 1442695040888963407ULL;
        return static_cast<double>(state >> 11) / 9007199254740992.0;
    }
};

/// A zig-zag raster: lines along X with random lengths, random stepovers in Y, random feeds,
/// and a rapid every few lines.
std::vector<Move> zigZag(int lines, std::uint64_t seed)
{
    Lcg rng{seed};
    std::vector<Move> moves;
    Vec4 p{};
    for (int i = 0; i < lines; ++i) {
        Vec4 q = p;
        q.x = (i % 2 == 0) ? 5.0 + 60.0 * rng.next() : 0.0;
        q.z = -rng.next();
        moves.push_back(feedTo(p, q, 300.0 + 3000.0 * rng.next()));
        p = q;
        q.y += 0.05 + 2.0 * rng.next();
        const bool rapid = rng.next() < 0.1;
        moves.push_back(rapid ? motion(Move::Rapid, p, q) : feedTo(p, q, 200.0 + 1000.0 * rng.next()));
        p = q;
    }
    return moves;
}

/// Reference planner for the tests: the whole program at once (no chunks), straight from the
/// formulas of time_estimate.hpp, for feed moves and rapids with no events.
std::vector<double> referencePlan(const std::vector<Move>& moves, const MotionLimits& lim)
{
    const std::size_t n = moves.size();
    std::vector<double> length(n), accel(n), nominal(n), junctionSq(n, 0.0), times(n);
    std::vector<std::array<double, 4>> unit(n);
    for (std::size_t k = 0; k < n; ++k) {
        const Move& m = moves[k];
        std::array<double, 4> d{m.end.x - m.start.x, m.end.y - m.start.y, m.end.z - m.start.z, m.end.a - m.start.a};
        length[k] = std::hypot(std::hypot(d[0], d[1]), std::hypot(d[2], d[3]));
        const double xyz = std::hypot(d[0], d[1], d[2]);
        double v = m.kind == Move::Rapid ? 1e300 : m.feed / 60.0 * length[k] / (xyz > 0 ? xyz : std::fabs(d[3]));
        double a = 1e300;
        for (int i = 0; i < 4; ++i) {
            unit[k][i] = d[i] / length[k];
            if (unit[k][i] != 0) {
                v = std::min(v, lim.maxRate[i] / 60.0 / std::fabs(unit[k][i]));
                a = std::min(a, lim.maxAccel[i] / std::fabs(unit[k][i]));
            }
        }
        nominal[k] = v;
        accel[k] = a;
        if (k == 0) continue;
        double cosTheta = 0, jn = 0;
        std::array<double, 4> j{};
        for (int i = 0; i < 4; ++i) {
            cosTheta -= unit[k - 1][i] * unit[k][i];
            j[i] = unit[k][i] - unit[k - 1][i];
            jn += j[i] * j[i];
        }
        double vjSq = 1e300;
        if (cosTheta > -1 + 1e-12) {
            double aj = 1e300;
            for (int i = 0; i < 4; ++i)
                if (j[i] != 0) aj = std::min(aj, lim.maxAccel[i] / std::fabs(j[i] / std::sqrt(jn)));
            const double s = std::sqrt(0.5 * (1 - cosTheta));
            vjSq = aj * lim.junctionDeviation * s / (1 - s);
        }
        junctionSq[k] = std::min({vjSq, nominal[k] * nominal[k], nominal[k - 1] * nominal[k - 1]});
    }
    std::vector<double> entrySq(n + 1, 0.0);
    for (std::size_t k = n; k-- > 0;) entrySq[k] = std::min(junctionSq[k], entrySq[k + 1] + 2 * accel[k] * length[k]);
    for (std::size_t k = 0; k < n; ++k)
        entrySq[k + 1] = std::min(entrySq[k + 1], entrySq[k] + 2 * accel[k] * length[k]);
    for (std::size_t k = 0; k < n; ++k) {
        const double vi = std::sqrt(entrySq[k]), ve = std::sqrt(entrySq[k + 1]), v = nominal[k], a = accel[k];
        const double up = (v * v - vi * vi) / (2 * a), down = (v * v - ve * ve) / (2 * a);
        if (up + down <= length[k]) {
            times[k] = trapezoid(length[k], v, a, vi, ve);
        } else {
            const double peak = std::sqrt((2 * a * length[k] + vi * vi + ve * ve) / 2);
            times[k] = (2 * peak - vi - ve) / a;
        }
    }
    return times;
}

TEST(TimeEstimate, LongStraightFeedIsATrapezoid)
{
    // 100 mm at 1200 mm/min = 20 mm/s, a = 100 mm/s^2: t = L/v + v/a = 5 + 0.2.
    const std::vector<Move> moves{feedTo({}, {100, 0, 0, 0}, 1200.0)};
    const TimeEstimate t = estimateTime(moves, limits());
    EXPECT_NEAR(t.totalSeconds, 5.2, 1e-12);
    EXPECT_NEAR(t.cuttingSeconds, 5.2, 1e-12);
    EXPECT_EQ(t.rapidSeconds, 0.0);
    ASSERT_EQ(t.moveSeconds.size(), 1u);
    EXPECT_NEAR(t.moveSeconds[0], 5.2, 1e-12);
    EXPECT_NEAR(t.naiveSeconds, 5.0, 1e-12);
}

TEST(TimeEstimate, ShortMoveIsATriangle)
{
    // 1 mm at 6000 mm/min = 100 mm/s needs 100 mm to reach: t = 2 sqrt(L/a).
    const std::vector<Move> moves{feedTo({}, {0, 1, 0, 0}, 6000.0)};
    const TimeEstimate t = estimateTime(moves, limits(12000.0, 100.0));
    EXPECT_NEAR(t.totalSeconds, 2.0 * std::sqrt(1.0 / 100.0), 1e-12);
    EXPECT_LT(t.naiveSeconds, t.totalSeconds);
}

TEST(TimeEstimate, DiagonalMoveTakesTheLowerAxisAcceleration)
{
    // u = (0.6, 0.8): a = min(1000 / 0.6, 100 / 0.8) = 125 mm/s^2 (Y governs).
    MotionLimits l = limits();
    l.maxAccel = {1000.0, 100.0, 1000.0, 1000.0};
    const std::vector<Move> moves{feedTo({}, {30, 40, 0, 0}, 600.0)};
    EXPECT_NEAR(estimateTime(moves, l).totalSeconds, 50.0 / 10.0 + 10.0 / 125.0, 1e-12);
    // The same move with the limits swapped: a = min(100 / 0.6, 1000 / 0.8) = 166.67 (X governs).
    l.maxAccel = {100.0, 1000.0, 1000.0, 1000.0};
    EXPECT_NEAR(estimateTime(moves, l).totalSeconds, 50.0 / 10.0 + 10.0 / (100.0 / 0.6), 1e-12);
}

TEST(TimeEstimate, FeedIsClampedToTheAxisRates)
{
    // 6000 mm/min programmed, Y limited to 300 mm/min = 5 mm/s: v = 5 / 0.8 = 6.25 mm/s.
    MotionLimits l = limits();
    l.maxRate = {6000.0, 300.0, 6000.0, 6000.0};
    const std::vector<Move> moves{feedTo({}, {30, 40, 0, 0}, 6000.0)};
    const TimeEstimate t = estimateTime(moves, l);
    EXPECT_NEAR(t.totalSeconds, 50.0 / 6.25 + 6.25 / 125.0, 1e-12);
    EXPECT_NEAR(t.naiveSeconds, 0.5, 1e-12); // length / programmed feed
}

TEST(TimeEstimate, RapidRunsAtTheFastestRateNoAxisExceeds)
{
    // Rapid (0,0,0) -> (100,0,-50): u = (2, 0, -1)/sqrt5. X 100 mm/s, Z 20 mm/s:
    // v = min(100 sqrt5 / 2, 20 sqrt5) = 20 sqrt5 (Z governs); a = min(1000 sqrt5 / 2, 400 sqrt5).
    MotionLimits l = limits();
    l.maxRate = {6000.0, 6000.0, 1200.0, 6000.0};
    l.maxAccel = {1000.0, 1000.0, 400.0, 1000.0};
    const double s5 = std::sqrt(5.0);
    const std::vector<Move> moves{motion(Move::Rapid, {}, {100, 0, -50, 0}, 123.0)};
    const TimeEstimate t = estimateTime(moves, l);
    const double length = 50.0 * s5, v = 20.0 * s5, a = 400.0 * s5;
    EXPECT_NEAR(t.rapidSeconds, length / v + v / a, 1e-12);
    EXPECT_NEAR(t.totalSeconds, t.rapidSeconds, 0.0);
    EXPECT_EQ(t.cuttingSeconds, 0.0);
    EXPECT_NEAR(t.naiveSeconds, length / v, 1e-12);
}

TEST(TimeEstimate, CollinearMovesEqualOneMove)
{
    const Vec4 a{1, 2, 3, 0}, b{13, -2, 5, 0}, c{43, -12, 10, 0};
    const std::vector<Move> two{feedTo(a, b, 900.0), feedTo(b, c, 900.0)};
    const std::vector<Move> one{feedTo(a, c, 900.0)};
    const TimeEstimate t2 = estimateTime(two, limits());
    const TimeEstimate t1 = estimateTime(one, limits());
    EXPECT_NEAR(t2.totalSeconds, t1.totalSeconds, 1e-9);
    EXPECT_NEAR(t2.moveSeconds[0] + t2.moveSeconds[1], t1.moveSeconds[0], 1e-9);
}

TEST(TimeEstimate, RightAngleCornerIsBetweenStraightAndFullStop)
{
    const double v = 20.0, a = 100.0, length = 50.0, delta = 0.01;
    const std::vector<Move> corner{feedTo({}, {50, 0, 0, 0}, 1200.0), feedTo({50, 0, 0, 0}, {50, 50, 0, 0}, 1200.0)};
    const std::vector<Move> straight{feedTo({}, {100, 0, 0, 0}, 1200.0)};
    MotionLimits l = limits(6000.0, a);
    l.junctionDeviation = delta;
    const double tCorner = estimateTime(corner, l).totalSeconds;
    const double tStraight = estimateTime(straight, l).totalSeconds;
    l.junctionDeviation = 0.0;
    const double tStop = estimateTime(corner, l).totalSeconds;

    EXPECT_NEAR(tStraight, 100.0 / v + v / a, 1e-12);
    EXPECT_NEAR(tStop, 2.0 * (length / v + v / a), 1e-12); // deviation 0: a full stop at the corner
    // Closed form: theta = 90 degrees, junction vector (-1, 1)/sqrt2 -> a_j = a sqrt2,
    // v_j^2 = a_j delta sin45 / (1 - sin45).
    const double s = std::sqrt(0.5);
    const double vj = std::sqrt(a * std::sqrt(2.0) * delta * s / (1.0 - s));
    ASSERT_LT(vj, v);
    EXPECT_NEAR(tCorner, 2.0 * trapezoid(length, v, a, 0.0, vj), 1e-12);
    EXPECT_LT(tStraight, tCorner);
    EXPECT_LT(tCorner, tStop);
}

TEST(TimeEstimate, ReversalStopsTheMachine)
{
    const std::vector<Move> back{feedTo({}, {50, 0, 0, 0}, 1200.0), feedTo({50, 0, 0, 0}, {0, 0, 0, 0}, 1200.0)};
    MotionLimits l = limits();
    l.junctionDeviation = 1.0; // large, still no speed through a reversal
    EXPECT_NEAR(estimateTime(back, l).totalSeconds, 2.0 * (50.0 / 20.0 + 20.0 / 100.0), 1e-12);
}

TEST(TimeEstimate, PureAMoveRunsInDegreesPerMinute)
{
    // A 0 -> 90 deg at F360 = 6 deg/s, 100 deg/s^2: t = 15 + 0.06.
    MotionLimits l = limits();
    l.maxRate = {6000.0, 6000.0, 6000.0, 36000.0};
    l.maxAccel = {500.0, 500.0, 500.0, 100.0};
    const std::vector<Move> moves{feedTo({}, {0, 0, 0, 90}, 360.0)};
    const TimeEstimate t = estimateTime(moves, l);
    EXPECT_NEAR(t.totalSeconds, 15.06, 1e-12);
    EXPECT_NEAR(t.naiveSeconds, 15.0, 1e-12);
    // Too fast for the A axis (900 deg/min): clamped.
    l.maxRate[3] = 900.0;
    const std::vector<Move> fast{feedTo({}, {0, 0, 0, 90}, 3600.0)};
    EXPECT_NEAR(estimateTime(fast, l).totalSeconds, 90.0 / 15.0 + 15.0 / 100.0, 1e-12);
}

TEST(TimeEstimate, CombinedXAMoveFeedAppliesToTheXyzLength)
{
    // X 10 mm with A 90 deg at F60 mm/min: the block lasts 10 s at cruise (A at 9 deg/s).
    MotionLimits l = limits(36000.0, 100.0);
    l.maxAccel = {50.0, 50.0, 50.0, 200.0};
    const std::vector<Move> moves{feedTo({}, {10, 0, 0, 90}, 60.0)};
    const double length = std::hypot(10.0, 90.0), v = length / 10.0;
    const double a = std::min(50.0 / (10.0 / length), 200.0 / (90.0 / length));
    const TimeEstimate t = estimateTime(moves, l);
    EXPECT_NEAR(t.totalSeconds, 10.0 + v / a, 1e-12);
    EXPECT_NEAR(t.naiveSeconds, 10.0, 1e-12);
}

TEST(TimeEstimate, InverseTimeMoveTakesItsProgrammedTimeWhenReachable)
{
    // G94 lead-in to 10 mm/s, then a G93 move of 10 mm in 1 s (10 mm/s), then a G93 lead-out:
    // the middle block enters and leaves at its nominal speed, so it takes exactly 1 s.
    const std::string text = "G21 G90 G94\nG1 X100 F600\nG93 G1 X110 F60\nG1 X210 F6\nG94\n";
    const InterpretResult r = interpretOk(text);
    ASSERT_EQ(r.moves.size(), 3u);
    ASSERT_TRUE(r.moves[1].inverseTime);
    const TimeEstimate t = estimateTime(r.moves, limits());
    EXPECT_NEAR(t.moveSeconds[1], 1.0, 1e-12);
    EXPECT_NEAR(t.totalSeconds, 210.0 / 10.0 + 10.0 / 100.0, 1e-9);

    // Alone, from rest to rest: the trapezoid with v = L / T.
    Move alone = feedTo({}, {10, 0, 0, 0}, 600.0);
    alone.inverseTime = true;
    alone.inverseTimeFeed = 60.0;
    EXPECT_NEAR(estimateTime(std::vector<Move>{alone}, limits()).totalSeconds, 1.0 + 10.0 / 100.0, 1e-12);
    // Faster than the axis allows (10 mm in 0.01 s): clamped to 100 mm/s.
    alone.inverseTimeFeed = 6000.0;
    const TimeEstimate clamped = estimateTime(std::vector<Move>{alone}, limits(6000.0, 100.0));
    EXPECT_NEAR(clamped.totalSeconds, 2.0 * std::sqrt(10.0 / 100.0), 1e-12);
    EXPECT_NEAR(clamped.naiveSeconds, 0.01, 1e-12);
}

TEST(TimeEstimate, DwellIsCountedAndStopsTheMachine)
{
    const std::vector<Move> moves{feedTo({}, {50, 0, 0, 0}, 1200.0),
                                  [] {
                                      Move d = event(Move::Dwell, {50, 0, 0, 0});
                                      d.seconds = 2.5;
                                      return d;
                                  }(),
                                  feedTo({50, 0, 0, 0}, {100, 0, 0, 0}, 1200.0)};
    const TimeEstimate t = estimateTime(moves, limits());
    EXPECT_NEAR(t.dwellSeconds, 2.5, 0.0);
    EXPECT_NEAR(t.moveSeconds[1], 2.5, 0.0);
    EXPECT_NEAR(t.totalSeconds, 2.5 + 2.0 * restToRest(50.0, 20.0, 100.0), 1e-12);
    EXPECT_NEAR(t.naiveSeconds, 2.5 + 5.0, 1e-12);
}

TEST(TimeEstimate, OperatorStopsAndSpindleStartsAreCountedApart)
{
    const Vec4 p{10, 0, 0, 0};
    std::vector<Move> moves;
    auto spindle = [&](Move::Kind kind, double rpm) {
        Move m = event(kind, p);
        m.spindle = rpm;
        return m;
    };
    moves.push_back(spindle(Move::SpindleOn, 12000.0)); // start: spin-up
    moves.push_back(feedTo({}, p, 600.0));
    moves.back().spindle = 12000.0;
    moves.push_back(spindle(Move::SpindleOn, 15000.0)); // speed change: no spin-up
    moves.push_back(spindle(Move::SpindleOff, 0.0));
    moves.push_back(event(Move::ToolChange, p)); // M6 and the M0 after it: one stop
    moves.push_back(event(Move::Pause, p));
    moves.push_back(spindle(Move::SpindleOn, -10000.0)); // start (M4): spin-up
    moves.push_back(spindle(Move::SpindleOn, 10000.0));  // reversal: spin-up
    moves.push_back(feedTo(p, {20, 0, 0, 0}, 600.0));
    moves.back().spindle = 10000.0;
    moves.push_back(event(Move::Pause, {20, 0, 0, 0})); // a second stop after motion
    moves.push_back(event(Move::End, {20, 0, 0, 0}));

    MotionLimits l = limits();
    l.toolChangeSeconds = 45.0;
    l.spindleSpinUpSeconds = 3.0;
    const TimeEstimate t = estimateTime(moves, l);
    EXPECT_EQ(t.pauses, 2);
    EXPECT_EQ(t.toolChanges, 1);
    EXPECT_EQ(t.spindleStarts, 3);
    EXPECT_NEAR(t.operatorSeconds, 90.0, 0.0);
    EXPECT_NEAR(t.spinUpSeconds, 9.0, 0.0);
    const double motionTime = 2.0 * restToRest(10.0, 10.0, 100.0);
    EXPECT_NEAR(t.cuttingSeconds, motionTime, 1e-12);
    EXPECT_NEAR(t.totalSeconds, motionTime + 9.0, 1e-12); // operator time not included
    EXPECT_NEAR(sum(t.moveSeconds), t.totalSeconds, 1e-12);
    EXPECT_EQ(t.moveSeconds[4], 0.0);
    EXPECT_EQ(t.moveSeconds[2], 0.0);
}

TEST(TimeEstimate, InterpretedProgramEqualsHandBuiltMoves)
{
    const std::string text = "G21 G90 G94\n"
                             "M3 S12000\n"
                             "G0 X10 Y5 Z2\n"
                             "G1 Z-1 F300\n"
                             "G1 X40 Y5 F1200\n"
                             "X40 Y25\n"
                             "G4 P1.5\n"
                             "G1 A90 F720\n"
                             "G1 X20 A180 F600\n"
                             "G0 Z10\n"
                             "M5\n"
                             "M2\n";
    const InterpretResult r = interpretOk(text);
    auto at = [](double x, double y, double z, double a) { return Vec4{x, y, z, a}; };
    std::vector<Move> hand;
    Move on = event(Move::SpindleOn);
    on.spindle = 12000.0;
    hand.push_back(on);
    hand.push_back(motion(Move::Rapid, at(0, 0, 0, 0), at(10, 5, 2, 0)));
    hand.push_back(feedTo(at(10, 5, 2, 0), at(10, 5, -1, 0), 300.0));
    hand.push_back(feedTo(at(10, 5, -1, 0), at(40, 5, -1, 0), 1200.0));
    hand.push_back(feedTo(at(40, 5, -1, 0), at(40, 25, -1, 0), 1200.0));
    Move dwell = event(Move::Dwell, at(40, 25, -1, 0));
    dwell.seconds = 1.5;
    hand.push_back(dwell);
    hand.push_back(feedTo(at(40, 25, -1, 0), at(40, 25, -1, 90), 720.0));
    hand.push_back(feedTo(at(40, 25, -1, 90), at(20, 25, -1, 180), 600.0));
    hand.push_back(motion(Move::Rapid, at(20, 25, -1, 180), at(20, 25, 10, 180)));
    hand.push_back(event(Move::SpindleOff, at(20, 25, 10, 180)));
    hand.push_back(event(Move::End, at(20, 25, 10, 180)));
    for (std::size_t i = 1; i < hand.size() - 2; ++i) hand[i].spindle = 12000.0;

    ASSERT_EQ(r.moves.size(), hand.size());
    MotionLimits l = limits(5000.0, 300.0);
    l.maxRate[2] = 2000.0;
    l.maxAccel[3] = 720.0;
    const TimeEstimate fromText = estimateTime(r.moves, l);
    const TimeEstimate fromHand = estimateTime(hand, l);
    for (std::size_t i = 0; i < hand.size(); ++i)
        EXPECT_DOUBLE_EQ(fromText.moveSeconds[i], fromHand.moveSeconds[i]) << i;
    EXPECT_DOUBLE_EQ(fromText.totalSeconds, fromHand.totalSeconds);
    EXPECT_DOUBLE_EQ(fromText.naiveSeconds, fromHand.naiveSeconds);
    EXPECT_EQ(fromText.spindleStarts, 1);
    EXPECT_NEAR(fromText.dwellSeconds, 1.5, 0.0);
    EXPECT_NEAR(fromText.totalSeconds,
                fromText.cuttingSeconds + fromText.rapidSeconds + fromText.dwellSeconds + fromText.spinUpSeconds,
                1e-12);
}

TEST(TimeEstimate, ArcIsBetweenNaiveAndStoppingAtEveryChord)
{
    // A half circle of radius 10 at 1200 mm/min, linearised by the interpreter.
    const InterpretResult r = interpretOk("G21 G90 G94\nG1 X10 F1200\nG3 X-10 Y0 I-10 J0\n");
    ASSERT_GT(r.moves.size(), 20u);
    MotionLimits l = limits(6000.0, 500.0);
    const TimeEstimate t = estimateTime(r.moves, l);
    l.junctionDeviation = 0.0;
    const TimeEstimate stopping = estimateTime(r.moves, l);
    EXPECT_NEAR(t.naiveSeconds, (10.0 + kPi * 10.0) / 20.0, 1e-4); // chords are a hair shorter
    EXPECT_GT(t.cuttingSeconds, t.naiveSeconds);
    EXPECT_LT(t.cuttingSeconds, stopping.cuttingSeconds);
    // A smooth arc is nearly at full speed: within the acceleration ramps of one stop and a
    // generous slow-down at the tangent discontinuity of the line to the arc.
    EXPECT_LT(t.cuttingSeconds, t.naiveSeconds + 3.0 * 20.0 / 500.0);
}

TEST(TimeEstimate, NeverBelowTheNaiveEstimateOnARandomRaster)
{
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        const std::vector<Move> moves = zigZag(3000, seed);
        MotionLimits l = limits(4000.0, 150.0);
        l.maxRate[1] = 2500.0;
        l.maxAccel[2] = 60.0;
        const TimeEstimate t = estimateTime(moves, l);
        EXPECT_GE(t.totalSeconds, t.naiveSeconds) << seed;
        EXPECT_NEAR(sum(t.moveSeconds), t.totalSeconds, 1e-9 * t.totalSeconds);
        for (std::size_t i = 0; i < moves.size(); ++i) {
            // Each feed move: at least its length at the programmed feed.
            const Move& m = moves[i];
            const double length = std::hypot(m.end.x - m.start.x, m.end.y - m.start.y, m.end.z - m.start.z);
            EXPECT_GT(t.moveSeconds[i], 0.0);
            if (m.kind == Move::Feed) {
                EXPECT_GE(t.moveSeconds[i], 60.0 * length / m.feed * (1.0 - 1e-12)) << i;
            }
        }
    }
}

TEST(TimeEstimate, ChunkedLookAheadEqualsTheWholeProgramPlan)
{
    // 2 x 6000 blocks without a stop: more than one chunk.
    const std::vector<Move> moves = zigZag(6000, 7);
    MotionLimits l = limits(4000.0, 150.0);
    l.maxAccel[1] = 80.0;
    l.junctionDeviation = 0.05;
    const TimeEstimate t = estimateTime(moves, l);
    const std::vector<double> reference = referencePlan(moves, l);
    ASSERT_EQ(reference.size(), t.moveSeconds.size());
    for (std::size_t i = 0; i < reference.size(); ++i)
        ASSERT_NEAR(t.moveSeconds[i], reference[i], 1e-9 * (1.0 + reference[i])) << i;

    // A drop-cutter-like line: 0.1 mm steps with small Z wiggles at a high feed, so that a
    // deceleration spans hundreds of blocks, and a sharp turn now and then.
    Lcg rng{3};
    std::vector<Move> wavy;
    Vec4 p{};
    for (int i = 0; i < 12000; ++i) {
        Vec4 q = p;
        if (i % 1500 == 1499) {
            q.y += 1.0;
        } else {
            q.x += (i / 1500 % 2 == 0 ? 0.1 : -0.1);
            q.z = 0.01 * (rng.next() - 0.5);
        }
        wavy.push_back(feedTo(p, q, 5000.0));
        p = q;
    }
    l = limits(6000.0, 50.0);
    const TimeEstimate tw = estimateTime(wavy, l);
    const std::vector<double> rw = referencePlan(wavy, l);
    for (std::size_t i = 0; i < rw.size(); ++i) ASSERT_NEAR(tw.moveSeconds[i], rw[i], 1e-9 * (1.0 + rw[i])) << i;
}

TEST(TimeEstimate, LongChainsOfTinyCollinearSegments)
{
    // 20000 segments along one line, cruising: the same as one move.
    const int n = 20000;
    const Vec4 dir{0.6, 0.0, 0.8, 0.0};
    auto point = [&](double s) { return Vec4{dir.x * s, dir.y * s, dir.z * s, 0.0}; };
    std::vector<Move> cruise;
    for (int i = 0; i < n; ++i) cruise.push_back(feedTo(point(0.01 * i), point(0.01 * (i + 1)), 600.0));
    const double oneMove =
        estimateTime(std::vector<Move>{feedTo(point(0), point(0.01 * n), 600.0)}, limits()).totalSeconds;
    EXPECT_NEAR(estimateTime(cruise, limits()).totalSeconds, oneMove, 1e-9 * oneMove);
    EXPECT_NEAR(oneMove, 200.0 / 10.0 + 10.0 / 125.0, 1e-12); // a = min(100 / 0.6, 100 / 0.8)

    // The same at a feed never reached: no block's entry is at its junction limit until the
    // stop, so the look-ahead must span the whole chain (triangle over 200 mm).
    std::vector<Move> sprint = cruise;
    for (Move& m : sprint) m.feed = 1e6;
    const double triangle = 2.0 * std::sqrt(200.0 / 125.0);
    EXPECT_NEAR(estimateTime(sprint, limits(1e7, 100.0)).totalSeconds, triangle, 1e-9 * triangle);
}

TEST(TimeEstimate, ZeroLengthMovesTakeNoTimeAndDoNotStop)
{
    const std::vector<Move> moves{feedTo({}, {50, 0, 0, 0}, 1200.0), feedTo({50, 0, 0, 0}, {50, 0, 0, 0}, 1200.0),
                                  feedTo({50, 0, 0, 0}, {100, 0, 0, 0}, 1200.0)};
    const TimeEstimate t = estimateTime(moves, limits());
    EXPECT_EQ(t.moveSeconds[1], 0.0);
    EXPECT_NEAR(t.totalSeconds, 100.0 / 20.0 + 20.0 / 100.0, 1e-9);
}

TEST(TimeEstimate, EmptyProgram)
{
    const TimeEstimate t = estimateTime(std::vector<Move>{}, limits());
    EXPECT_EQ(t.totalSeconds, 0.0);
    EXPECT_TRUE(t.moveSeconds.empty());
}

TEST(TimeEstimate, BadLimitsAreUsageErrors)
{
    const std::vector<Move> moves{feedTo({}, {10, 0, 0, 0}, 600.0)};
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const double inf = std::numeric_limits<double>::infinity();
    for (int axis = 0; axis < 4; ++axis) {
        for (double bad : {0.0, -1.0, nan, inf}) {
            MotionLimits l = limits();
            l.maxRate[axis] = bad;
            EXPECT_THROW(estimateTime(moves, l), fresa::core::UsageError) << axis << " rate " << bad;
            l = limits();
            l.maxAccel[axis] = bad;
            EXPECT_THROW(estimateTime(moves, l), fresa::core::UsageError) << axis << " accel " << bad;
        }
    }
    for (double bad : {-0.1, nan}) {
        MotionLimits l = limits();
        l.junctionDeviation = bad;
        EXPECT_THROW(estimateTime(moves, l), fresa::core::UsageError);
        l = limits();
        l.toolChangeSeconds = bad;
        EXPECT_THROW(estimateTime(moves, l), fresa::core::UsageError);
        l = limits();
        l.spindleSpinUpSeconds = bad;
        EXPECT_THROW(estimateTime(moves, l), fresa::core::UsageError);
    }
    try {
        MotionLimits l = limits();
        l.maxAccel[3] = -5.0;
        estimateTime(moves, l);
        FAIL();
    } catch (const fresa::core::UsageError& e) {
        EXPECT_NE(std::string(e.what()).find("acceleration of axis A"), std::string::npos) << e.what();
    }
    EXPECT_NO_THROW(estimateTime(moves, limits()));
}

TEST(TimeEstimate, BadMovesAreInputErrors)
{
    Move nanMove = feedTo({}, {std::numeric_limits<double>::quiet_NaN(), 0, 0, 0}, 600.0);
    nanMove.line = 7;
    try {
        estimateTime(std::vector<Move>{nanMove}, limits());
        FAIL();
    } catch (const fresa::core::InputError& e) {
        EXPECT_NE(std::string(e.what()).find("line 7"), std::string::npos) << e.what();
    }
    EXPECT_THROW(estimateTime(std::vector<Move>{feedTo({}, {1, 0, 0, 0}, 0.0)}, limits()), fresa::core::InputError);
    Move g93 = feedTo({}, {1, 0, 0, 0}, 600.0);
    g93.inverseTime = true;
    EXPECT_THROW(estimateTime(std::vector<Move>{g93}, limits()), fresa::core::InputError);
    Move dwell = event(Move::Dwell);
    dwell.seconds = -1.0;
    EXPECT_THROW(estimateTime(std::vector<Move>{dwell}, limits()), fresa::core::InputError);
}

TEST(TimeEstimate, ParamTableDeclaresTheScalarLimits)
{
    const auto& table = motionLimitsParamTable();
    EXPECT_TRUE(table.contains("junction-deviation"));
    EXPECT_TRUE(table.contains("tool-change-time"));
    EXPECT_TRUE(table.contains("spin-up-time"));
    MotionLimits l = limits();
    table.set(l, "junction-deviation", "0.02");
    EXPECT_EQ(l.junctionDeviation, 0.02);
    EXPECT_THROW(table.set(l, "junction-deviation", "-1"), fresa::core::UsageError);
}

TEST(TimeEstimate, ReportsProgressAndHonoursCancel)
{
    const std::vector<Move> moves = zigZag(100, 5);
    fresa::core::NullProgress progress;
    EXPECT_NO_THROW(estimateTime(moves, limits(), &progress));
    progress.requestCancel();
    EXPECT_THROW(estimateTime(moves, limits(), &progress), fresa::core::Cancelled);
}

TEST(TimeEstimate, Deterministic)
{
    const std::vector<Move> moves = zigZag(2000, 11);
    const TimeEstimate a = estimateTime(moves, limits());
    const TimeEstimate b = estimateTime(moves, limits());
    EXPECT_EQ(a.moveSeconds, b.moveSeconds);
    EXPECT_EQ(a.totalSeconds, b.totalSeconds);
}

} // namespace
