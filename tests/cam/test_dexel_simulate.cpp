// Tests of DexelStock::simulate(): a batch gives the very state and figures of cut() + collisionVolume() move by move.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// simulate() runs the grids (and bands of brick rows) as independent streams over a whole
// batch, the contact checks inside the streams right after their move's cut, and reduces
// the sums in a fixed order. These tests replay the same moves one call at a time on a
// copy of the stock and require bit-identical removed volumes, contact volumes and rays,
// whatever the thread count; and that the contacts see the material as it is right after
// their own move (a shank pushed through material another move of the batch removes later).
#include "fresa/cam/dexel_stock.hpp"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <random>
#include <vector>

namespace fresa::cam {
namespace {

using core::Vec3;

SimCutter cutterOf(CutterShape shape)
{
    SimCutter c;
    c.shape = shape;
    c.diameter = 2.0;
    c.cornerRadius = shape == CutterShape::Bull ? 0.4 : shape == CutterShape::Ball ? 1.0 : 0.0;
    c.fluteLength = 3.0;
    c.shankDiameter = 3.0;
    return c;
}

/// Random moves near and inside a 16 mm x 20 mm cylinder: A sweeps, fixed-A level moves,
/// plunges, fixed end-setup moves; each with a shank and a holder check.
std::vector<DexelStock::SimMove> randomMoves(const std::vector<SimCutter>& cutters, const Eigen::Matrix3d& endRotation,
                                             const Vec3& endOffset, int count, unsigned seed)
{
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> x(1.0, 19.0), yz(-9.0, 9.0), z(4.0, 9.0), a(-90.0, 90.0), u(0.0, 1.0);
    std::vector<DexelStock::SimMove> moves;
    for (int i = 0; i < count; ++i) {
        DexelStock::SimMove m;
        m.cutter = &cutters[static_cast<std::size_t>(i) % cutters.size()];
        const double kind = u(rng);
        m.from = {x(rng), yz(rng) * 0.5, z(rng), a(rng)};
        m.to = m.from;
        if (kind < 0.3) {  // level move at fixed A
            m.to.x = x(rng);
            m.to.y = yz(rng) * 0.5;
        } else if (kind < 0.5) {  // A sweep
            m.to.a = m.from.a + 40.0 * (u(rng) - 0.5);
            m.to.x += 0.5;
        } else if (kind < 0.65) {  // plunge / ramp
            m.to.z -= 2.0 * u(rng);
            m.to.x += u(rng);
        } else {  // end setup: fixed frame, 3-axis
            m.fixedFrame = true;
            m.stockToWorkRotation = endRotation;
            m.offset = endOffset;
            m.from = {yz(rng), yz(rng), 2.0 + 3.0 * u(rng), 0.0};
            m.to = {yz(rng), yz(rng), 2.0 + 3.0 * u(rng), 0.0};
        }
        m.chordTolerance = 0.01;
        m.contacts[0] = {*m.cutter, 4.0, 0.2};
        SimCutter holder = *m.cutter;
        holder.fluteLength = 5.0;
        holder.shankDiameter = 8.0;
        m.contacts[1] = {holder, 6.0, 1.0};
        m.contactCount = 2;
        moves.push_back(m);
    }
    return moves;
}

std::vector<DexelStock::SimOutcome> oneByOne(DexelStock& s, const std::vector<DexelStock::SimMove>& moves)
{
    std::vector<DexelStock::SimOutcome> out;
    for (const auto& m : moves) {
        DexelStock::SimOutcome o;
        const Vec3 f(m.from.x, m.from.y, m.from.z), t(m.to.x, m.to.y, m.to.z);
        o.removed = m.fixedFrame ? s.cut(*m.cutter, f, t, m.stockToWorkRotation, m.offset, m.chordTolerance)
                                 : s.cut(*m.cutter, m.from, m.to, m.chordTolerance);
        for (int j = 0; j < m.contactCount; ++j) {
            const auto& c = m.contacts[static_cast<std::size_t>(j)];
            o.contact[static_cast<std::size_t>(j)] =
                m.fixedFrame ? s.collisionVolume(c.part, c.length, f, t, m.stockToWorkRotation, m.offset, c.sampleSpacing)
                             : s.collisionVolume(c.part, c.length, m.from, m.to, c.sampleSpacing);
        }
        out.push_back(o);
    }
    return out;
}

void expectSameRays(const DexelStock& a, const DexelStock& b)
{
    ASSERT_EQ(a.gridSize(), b.gridSize());
    const auto n = a.gridSize();
    std::size_t rays = 0, differing = 0;
    for (int d = 0; d < 3; ++d) {
        const int n1 = n[static_cast<std::size_t>((d + 1) % 3)], n2 = n[static_cast<std::size_t>((d + 2) % 3)];
        for (int i2 = 0; i2 < n2; ++i2)
            for (int i1 = 0; i1 < n1; ++i1) {
                const auto x = a.rayIntervals(d, i1, i2), y = b.rayIntervals(d, i1, i2);
                ++rays;
                bool same = x.size() == y.size();
                for (std::size_t k = 0; same && k < x.size(); ++k) same = x[k].lo == y[k].lo && x[k].hi == y[k].hi;
                if (!same) ++differing;
            }
    }
    EXPECT_GT(rays, 0u);
    EXPECT_EQ(differing, 0u);
}

TEST(DexelSimulate, BatchMatchesMoveByMoveBitForBit)
{
    const std::vector<SimCutter> cutters = {cutterOf(CutterShape::Ball), cutterOf(CutterShape::Flat),
                                            cutterOf(CutterShape::Bull)};
    // End setup: the stock's +X end up (work +Z along stock +X), its face at work Z = 4.
    Eigen::Matrix3d rot;
    rot << 0, 1, 0, 0, 0, 1, 1, 0, 0;
    const Vec3 off(0, 0, -16.0);
    const auto moves = randomMoves(cutters, rot, off, 120, 7);
    const DexelStock start = DexelStock::cylinder(16.0, 20.0, 0.1);

    DexelStock serial = start;
    const auto expected = oneByOne(serial, moves);
    double removed = 0.0;
    int contactsHit = 0;
    for (const auto& o : expected) {
        removed += o.removed;
        contactsHit += (o.contact[0] > 0) + (o.contact[1] > 0);
    }
    ASSERT_GT(removed, 10.0);  // the moves do cut
    ASSERT_GT(contactsHit, 5);  // and their shanks and holders meet material

    for (int threads : {1, 2, 3}) {
        tbb::global_control gc(tbb::global_control::max_allowed_parallelism, static_cast<std::size_t>(threads));
        DexelStock batched = start;
        // Two batches: the second starts from the state the first left.
        const std::vector<DexelStock::SimMove> first(moves.begin(), moves.begin() + 50),
            second(moves.begin() + 50, moves.end());
        auto got = batched.simulate(first);
        const auto rest = batched.simulate(second);
        got.insert(got.end(), rest.begin(), rest.end());
        ASSERT_EQ(got.size(), expected.size());
        for (std::size_t i = 0; i < got.size(); ++i) {
            EXPECT_EQ(got[i].removed, expected[i].removed) << "move " << i << ", " << threads << " threads";
            EXPECT_EQ(got[i].contact[0], expected[i].contact[0]) << "move " << i;
            EXPECT_EQ(got[i].contact[1], expected[i].contact[1]) << "move " << i;
        }
        EXPECT_EQ(batched.volume(), serial.volume());
        expectSameRays(batched, serial);
    }
}

TEST(DexelSimulate, ContactSeesTheMaterialRightAfterItsMove)
{
    // A ball plunges its shank into the side of the stock; a later move of the same batch
    // removes that material. The first move's contact must still see it.
    SimCutter c = cutterOf(CutterShape::Ball);
    DexelStock s = DexelStock::cylinder(16.0, 20.0, 0.1);
    SimCutter big = cutterOf(CutterShape::Flat);
    big.diameter = 6.0;
    big.fluteLength = 20.0;
    std::vector<DexelStock::SimMove> moves(2);
    moves[0].cutter = &c;
    moves[0].from = {10.0, 0.0, 12.0, 0.0};
    moves[0].to = {10.0, 0.0, 4.0, 0.0};  // tip 4 mm below the top: the shank (from 3 mm up) meets ~1 mm
    moves[0].contacts[0] = {c, 5.0, 0.0};
    moves[0].contactCount = 1;
    moves[1].cutter = &big;
    moves[1].from = {10.0, 0.0, 20.0, 0.0};
    moves[1].to = {10.0, 0.0, 2.0, 0.0};  // clears everything around the first move
    moves[1].contacts[0] = {c, 5.0, 0.0};
    moves[1].contactCount = 1;
    const auto got = s.simulate(moves);
    EXPECT_GT(got[0].contact[0], 0.1);
    EXPECT_EQ(got[1].contact[0], 0.0);  // the 6 mm flat's own sweep left nothing for the shank
    EXPECT_GT(got[1].removed, got[0].removed);
}

TEST(DexelSimulate, ValidatesEveryMoveBeforeCutting)
{
    SimCutter c = cutterOf(CutterShape::Ball);
    DexelStock s = DexelStock::cylinder(16.0, 20.0, 0.1);
    const double before = s.volume();
    std::vector<DexelStock::SimMove> moves(2);
    moves[0].cutter = &c;
    moves[0].from = {10.0, 0.0, 12.0, 0.0};
    moves[0].to = {10.0, 0.0, 4.0, 0.0};
    moves[1].cutter = &c;
    moves[1].chordTolerance = -1.0;
    EXPECT_THROW(s.simulate(moves), core::UsageError);
    EXPECT_EQ(s.volume(), before);
    moves[1].chordTolerance = 0.01;
    moves[1].cutter = nullptr;
    EXPECT_THROW(s.simulate(moves), core::UsageError);
    EXPECT_TRUE(s.simulate({}).empty());
}

} // namespace
} // namespace fresa::cam
