// Fresa — the rotary finishing's line drop-cutter index (radial_index.hpp): X buckets over turned triangles.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The per-triangle arithmetic (packed triangle, cutter constants, contact, list order) is
// DropCutter's own, from drop_contact.hpp: the line index answers as DropCutter bit for bit
// (Index::scan repeats DropCutter's scanList test for test, reading the box before the
// lazily packed triangle).
#include "fresa/cam/radial_index.hpp"

#include "drop_contact.hpp"

#include "fresa/core/error.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <string>

namespace fresa::cam {

using namespace contact;

struct LineDropCutter::Index {
    const TriangleCorners* corners = nullptr;  ///< the caller's triangles (stock frame)
    double cosA = 1, sinA = 0;
    // Per kept triangle: its member index, its XY box in the turned frame (the box test
    // needs nothing more) and, once it has been tested, its full record.
    std::vector<std::uint32_t> member;
    struct Box {
        double xmin, xmax, ymin, ymax;
    };
    std::vector<Box> boxes;
    std::unique_ptr<Tri[]> tris;       ///< valid where packed[k]
    std::vector<std::uint8_t> packed;
    // Buckets along X: bucket i covers [x0 + i w, x0 + (i + 1) w); a triangle is listed in
    // every bucket its X extent [xmin, xmax] meets.
    double x0 = 0, invWidth = 1;
    int buckets = 0;
    std::vector<std::uint32_t> bucketStart;  ///< buckets + 1 offsets into entries
    std::vector<Entry> entries;              ///< per bucket, sorted by top descending (Entry::tri = kept index)
    std::vector<float> bucketTop;            ///< top of a bucket's first entry, -inf when empty
    std::vector<Entry> big;                  ///< triangles over many buckets, sorted by top descending

    /// Bucket of a coordinate, clamped to [-1, buckets] in double first (far queries cannot
    /// overflow). Monotone in v: a triangle whose extent meets [lo, hi] is listed in one of
    /// the buckets bucketOf(lo) .. bucketOf(hi).
    int bucketOf(double v) const
    {
        return static_cast<int>(std::clamp(std::floor((v - x0) * invWidth), -1.0, static_cast<double>(buckets)));
    }
    const Tri& tri(std::uint32_t k);
    double scan(const Query& q, const Entry* begin, const Entry* end, double best);
    double drop(const Query& q);
};

namespace {

/// A bucket a few times the mean triangle extent keeps most triangles in 1-3 buckets;
/// triangles over more than this many buckets go to the shared list.
constexpr double kBucketPerTriangleExtent = 2.0;
constexpr int kBigTriangleBuckets = 64;
/// Slack (mm) on the culls along Y and X: they keep every triangle DropCutter's box test
/// (distance from the axis to the triangle's XY box <= R) could accept, rounding included;
/// a triangle kept in excess is refused by that same test in scan.
constexpr double kCullSlack = 1e-6;

/// The turn of RadialDrop (rotary.cpp), the same operations.
core::Vec3 turnAboutX(const core::Vec3& p, double c, double s)
{
    return {p.x(), c * p.y() - s * p.z(), s * p.y() + c * p.z()};
}

} // namespace

const Tri& LineDropCutter::Index::tri(std::uint32_t k)
{
    Tri& t = tris[k];
    if (packed[k]) return t;
    packed[k] = 1;
    // As RadialDrop::build turned the corners for a DropCutter, and as DropCutter's
    // constructor packs them: the same operations, so the same bits.
    const TriangleCorners& tc = corners[member[k]];
    const core::Vec3 a = turnAboutX(tc.a, cosA, sinA), b = turnAboutX(tc.b, cosA, sinA),
                     c = turnAboutX(tc.c, cosA, sinA);
    t.ax = a.x(), t.ay = a.y(), t.az = a.z();
    t.bx = b.x(), t.by = b.y(), t.bz = b.z();
    t.cx = c.x(), t.cy = c.y(), t.cz = c.z();
    core::Vec3 n = (b - a).cross(c - a);
    const double len = n.norm();
    if (len > 0.0 && std::isfinite(len)) {
        n /= len;
        if (n.z() < 0.0) n = -n;
    } else {
        n = core::Vec3::Zero();
    }
    t.nx = n.x(), t.ny = n.y(), t.nz = n.z();
    t.d = n.dot(a);
    t.nxyLen = std::hypot(n.x(), n.y());
    const Box& box = boxes[k];
    t.xmin = box.xmin, t.xmax = box.xmax, t.ymin = box.ymin, t.ymax = box.ymax;
    return t;
}

/// DropCutter's scanList: runs the entries while their top is above the best, the same
/// box tests in the same order, then the same contact.
double LineDropCutter::Index::scan(const Query& q, const Entry* begin, const Entry* end, double best)
{
    const double xlo = q.x - q.R, xhi = q.x + q.R, ylo = q.y - q.R, yhi = q.y + q.R;
    for (const Entry* e = begin; e != end; ++e) {
        if (static_cast<double>(e->top) <= best) break;
        const Box& t = boxes[e->tri];
        if (t.xmin > xhi || t.xmax < xlo || t.ymin > yhi || t.ymax < ylo) continue;
        // Distance from the axis to the triangle's box: farther than R touches nothing.
        const double dx = std::max({t.xmin - q.x, 0.0, q.x - t.xmax});
        const double dy = std::max({t.ymin - q.y, 0.0, q.y - t.ymax});
        if (dx * dx + dy * dy > q.R2) continue;
        best = std::max(best, triangleContact(q, tri(e->tri), best));
    }
    return best;
}

LineDropCutter::LineDropCutter(std::span<const TriangleCorners> triangles, std::span<const std::uint32_t> members,
                               double cosA, double sinA, double reach, std::span<const double> xs)
    : xs_(xs.begin(), xs.end()), reach_(reach)
{
    if (!(reach > 0) || !std::isfinite(reach))
        throw core::UsageError("line drop-cutter: reach must be > 0 mm and finite, got " + num(reach));
    for (std::size_t i = 0; i < xs_.size(); ++i)
        if (!std::isfinite(xs_[i]) || (i > 0 && xs_[i] < xs_[i - 1]))
            throw core::UsageError("line drop-cutter: the query positions must be finite and ascending (position " +
                                   std::to_string(i) + ")");
    auto index = std::make_unique<Index>();
    index->corners = triangles.data();
    index->cosA = cosA, index->sinA = sinA;
    index->member.reserve(members.size());
    index->boxes.reserve(members.size());
    std::vector<float> top;
    top.reserve(members.size());
    const double margin = reach + kCullSlack;
    // Along X: a triangle is wanted when its X extent comes within reach of a queried X (the
    // turn keeps x, so this is decided before turning).
    const auto nearQuery = [&](double xlo, double xhi) {
        if (xs_.empty()) return true;
        const auto it = std::lower_bound(xs_.begin(), xs_.end(), xlo - margin);
        return it != xs_.end() && *it <= xhi + margin;
    };
    double extentSum = 0.0;
    for (const std::uint32_t m : members) {
        if (m >= triangles.size())
            throw core::InputError("line drop-cutter: member " + std::to_string(m) + " is not one of the " +
                                   std::to_string(triangles.size()) + " triangles");
        const TriangleCorners& tc = triangles[m];
        const double xmin = std::min({tc.a.x(), tc.b.x(), tc.c.x()}), xmax = std::max({tc.a.x(), tc.b.x(), tc.c.x()});
        if (!nearQuery(xmin, xmax)) continue;
        // The turned y and z, as turnAboutX computes them (the box and the top must be the
        // numbers DropCutter sees).
        const double ya = cosA * tc.a.y() - sinA * tc.a.z(), yb = cosA * tc.b.y() - sinA * tc.b.z(),
                     yc = cosA * tc.c.y() - sinA * tc.c.z();
        const double ymin = std::min({ya, yb, yc}), ymax = std::max({ya, yb, yc});
        if (std::max({ymin, 0.0, -ymax}) > margin) continue;  // no cutter on y = 0 reaches it
        const double za = sinA * tc.a.y() + cosA * tc.a.z(), zb = sinA * tc.b.y() + cosA * tc.b.z(),
                     zc = sinA * tc.c.y() + cosA * tc.c.z();
        index->member.push_back(m);
        index->boxes.push_back({xmin, xmax, ymin, ymax});
        top.push_back(roundUpToFloat(std::max({za, zb, zc})));
        extentSum += xmax - xmin;
    }
    const std::size_t n = index->member.size();
    if (n > std::numeric_limits<std::uint32_t>::max())
        throw core::InputError("line drop-cutter: too many triangles (" + std::to_string(n) + ")");
    index->tris.reset(new Tri[n]);  // packed on first use
    index->packed.assign(n, 0);
    if (n > 0) {
        double lo = std::numeric_limits<double>::infinity(), hi = -lo;
        for (const auto& b : index->boxes) lo = std::min(lo, b.xmin), hi = std::max(hi, b.xmax);
        const double span = hi - lo;
        // Bucket width: a few mean triangle extents, no more buckets than 4 per triangle.
        double width = kBucketPerTriangleExtent * extentSum / static_cast<double>(n);
        width = std::max({width, span / (4.0 * static_cast<double>(n)), 1e-9 * span, 1e-12});
        const int buckets = std::max(1, static_cast<int>(std::min(1048576.0, std::ceil(span / width + 1e-9))));
        width = std::max(width, span / buckets);
        index->x0 = lo, index->invWidth = 1.0 / width, index->buckets = buckets;
        const auto range = [&](std::size_t k, int& i0, int& i1) {
            i0 = std::clamp(index->bucketOf(index->boxes[k].xmin), 0, buckets - 1);
            i1 = std::clamp(index->bucketOf(index->boxes[k].xmax), 0, buckets - 1);
        };
        std::vector<std::uint32_t> count(static_cast<std::size_t>(buckets) + 1, 0);
        std::vector<std::uint8_t> isBig(n, 0);
        for (std::size_t k = 0; k < n; ++k) {
            int i0, i1;
            range(k, i0, i1);
            if (i1 - i0 + 1 > kBigTriangleBuckets) {
                isBig[k] = 1;
                continue;
            }
            for (int i = i0; i <= i1; ++i) ++count[static_cast<std::size_t>(i) + 1];
        }
        std::partial_sum(count.begin(), count.end(), count.begin());
        index->bucketStart = count;
        index->entries.resize(count.back());
        std::vector<std::uint32_t> fill(count.begin(), count.end() - 1);
        for (std::size_t k = 0; k < n; ++k) {
            const Entry e{top[k], static_cast<std::uint32_t>(k)};
            if (isBig[k]) {
                index->big.push_back(e);
                continue;
            }
            int i0, i1;
            range(k, i0, i1);
            for (int i = i0; i <= i1; ++i) index->entries[fill[static_cast<std::size_t>(i)]++] = e;
        }
        const auto order = [](const Entry& l, const Entry& r) { return byTopDescending(l, r); };
        index->bucketTop.assign(static_cast<std::size_t>(buckets), -std::numeric_limits<float>::infinity());
        for (std::size_t i = 0; i < static_cast<std::size_t>(buckets); ++i) {
            Entry* b = index->entries.data() + index->bucketStart[i];
            Entry* e = index->entries.data() + index->bucketStart[i + 1];
            std::sort(b, e, order);
            if (b != e) index->bucketTop[i] = b->top;
        }
        std::sort(index->big.begin(), index->big.end(), order);
    }
    index_ = std::move(index);
}

LineDropCutter::~LineDropCutter() = default;
LineDropCutter::LineDropCutter(LineDropCutter&&) noexcept = default;
LineDropCutter& LineDropCutter::operator=(LineDropCutter&&) noexcept = default;

std::size_t LineDropCutter::triangleCount() const { return index_->member.size(); }

double LineDropCutter::Index::drop(const Query& q)
{
    double best = -kInf;
    best = scan(q, big.data(), big.data() + big.size(), best);
    if (buckets == 0) return best;
    // Every triangle whose X extent meets [x - R, x + R] (with slack) is in these buckets;
    // the others fail the box test anyway.
    const int i0 = std::max(0, bucketOf(q.x - q.R - kCullSlack));
    const int i1 = std::min(buckets - 1, bucketOf(q.x + q.R + kCullSlack));
    if (i0 > i1) return best;
    const auto visit = [&](int i) {
        const auto b = static_cast<std::size_t>(i);
        if (static_cast<double>(bucketTop[b]) <= best) return;
        best = scan(q, entries.data() + bucketStart[b], entries.data() + bucketStart[b + 1], best);
    };
    // The centre bucket first: its triangles usually give a high best that prunes the rest.
    const int ic = std::clamp(bucketOf(q.x), i0, i1);
    visit(ic);
    for (int i = i0; i <= i1; ++i)
        if (i != ic) visit(i);
    return best;
}

double LineDropCutter::drop(const Cutter& cutter, double x, double floor)
{
    if (!std::isfinite(x)) throw core::UsageError("line drop-cutter: non-finite position x = " + num(x));
    Query q = makeQuery(cutter);
    if (q.R > reach_)
        throw core::UsageError("line drop-cutter: cutter radius " + num(q.R) + " mm exceeds the index's reach " +
                               num(reach_) + " mm");
    if (!xs_.empty()) {
        const auto it = std::lower_bound(xs_.begin(), xs_.end(), x - 1e-9);
        if (it == xs_.end() || *it > x + 1e-9)
            throw core::UsageError("line drop-cutter: x = " + num(x) + " mm is not one of the positions it was built for");
    }
    q.x = x, q.y = 0.0;
    return std::max(floor, index_->drop(q));
}

} // namespace fresa::cam
