// Fresa — z-level roughing: distance-field contours, climb orientation, entries and links.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// See fresa/cam/roughing.hpp for the method. Phase 1 plans each level independently (in
// parallel): masks, distance transforms, contours, nesting order. Phase 2 walks the levels
// in order and turns the contours into moves, tracking the remaining material top so that
// entries and links know what is already cleared.
#include "fresa/cam/roughing.hpp"

#include "fresa/core/error.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <locale>
#include <limits>
#include <numbers>
#include <sstream>

namespace fresa::cam {

const core::ParamTable<RoughingParams>& roughingParamTable()
{
    static const core::ParamTable<RoughingParams> table{
        {"stepdown", &RoughingParams::stepdown, "mm", 1e-3, 1000.0,
         "depth per Z level of the roughing (at most the flute length)"},
        {"rough-stepover", &RoughingParams::stepover, "", 1e-3, 1.0,
         "distance between roughing passes as a fraction of the cutter diameter"},
        {"ramp-angle", &RoughingParams::rampAngleDeg, "deg", 1e-3, 30.0,
         "descent angle of helix and ramp entries into material"},
        {"helix-diameter", &RoughingParams::helixDiameter, "", 1e-3, 2.0,
         "helix entry diameter as a fraction of the cutter diameter"},
        {"level-clearance", &RoughingParams::levelClearance, "mm", 1e-3, 1000.0,
         "height above the level (or the material) for short lifts and approaches"}};
    return table;
}

namespace {

constexpr double kEps = 1e-6;         // mm: "above the level" tolerance
constexpr double kHelixSagitta = 0.02;    // mm: helix chords (a roughing bore, finished later)
constexpr double kEdtInf = 1e20;      // squared cell distance meaning "no site"
constexpr double kAirGap = 0.05;      // mm above the material where a helix or ramp starts

struct P2 {
    double x = 0, y = 0;
};
inline P2 operator+(P2 a, P2 b) { return {a.x + b.x, a.y + b.y}; }
inline P2 operator-(P2 a, P2 b) { return {a.x - b.x, a.y - b.y}; }
inline P2 operator*(double s, P2 a) { return {s * a.x, s * a.y}; }
inline double dot(P2 a, P2 b) { return a.x * b.x + a.y * b.y; }
inline double norm(P2 a) { return std::sqrt(dot(a, a)); }

/// Distance from p to segment ab.
double segmentDistance(P2 p, P2 a, P2 b)
{
    const P2 ab = b - a;
    const double l2 = dot(ab, ab);
    double t = l2 > 0 ? dot(p - a, ab) / l2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    return norm(p - (a + t * ab));
}

/// 1D lower envelope of parabolas (Felzenszwalb & Huttenlocher 2012): d[q] = min_p (q-p)^2 + f[p].
void edt1d(const double* f, double* d, int n, int* v, double* zb)
{
    int k = 0;
    v[0] = 0;
    zb[0] = -kEdtInf * 10;
    zb[1] = kEdtInf * 10;
    for (int q = 1; q < n; ++q) {
        double s = ((f[q] + double(q) * q) - (f[v[k]] + double(v[k]) * v[k])) / (2.0 * q - 2.0 * v[k]);
        while (k > 0 && s <= zb[k]) {
            --k;
            s = ((f[q] + double(q) * q) - (f[v[k]] + double(v[k]) * v[k])) / (2.0 * q - 2.0 * v[k]);
        }
        ++k;
        v[k] = q;
        zb[k] = s;
        zb[k + 1] = kEdtInf * 10;
    }
    k = 0;
    for (int q = 0; q < n; ++q) {
        while (zb[k + 1] < q) ++k;
        const double dq = double(q - v[k]);
        d[q] = std::min(kEdtInf, dq * dq + f[v[k]]);
    }
}

/// Exact squared Euclidean distance (in cells^2) from each cell to the nearest site.
void edt(const std::vector<char>& site, int nx, int ny, std::vector<double>& out)
{
    const int m = std::max(nx, ny);
    std::vector<double> f(m), d(m), zb(m + 1);
    std::vector<int> v(m);
    out.assign(std::size_t(nx) * ny, kEdtInf);
    for (int j = 0; j < ny; ++j) {
        for (int i = 0; i < nx; ++i) f[i] = site[std::size_t(j) * nx + i] ? 0.0 : kEdtInf;
        edt1d(f.data(), d.data(), nx, v.data(), zb.data());
        for (int i = 0; i < nx; ++i) out[std::size_t(j) * nx + i] = d[i];
    }
    for (int i = 0; i < nx; ++i) {
        for (int j = 0; j < ny; ++j) f[j] = out[std::size_t(j) * nx + i];
        edt1d(f.data(), d.data(), ny, v.data(), zb.data());
        for (int j = 0; j < ny; ++j) out[std::size_t(j) * nx + i] = d[j];
    }
}

/// Geometry and data shared by every level.
struct Context {
    const RoughingInput& in;
    const RoughingParams& par;
    int nx, ny;
    double x0, y0, c;
    double R, D, step, s0, helixR, tanA;
    const std::vector<double>& top0;
    const std::vector<double>& floor;

    std::size_t n() const { return std::size_t(nx) * ny; }
    P2 centre(std::size_t idx) const
    {
        return {x0 + double(idx % nx) * c, y0 + double(idx / nx) * c};
    }
    /// Nearest cell of a point, -1 outside the grid.
    long nearest(P2 p) const
    {
        const long i = std::lround((p.x - x0) / c), j = std::lround((p.y - y0) / c);
        if (i < 0 || j < 0 || i >= nx || j >= ny) return -1;
        return j * nx + i;
    }
    bool centreAllowed(P2 p, double h) const
    {
        const long idx = nearest(p);
        return idx >= 0 && floor[std::size_t(idx)] <= h;
    }
    /// The cutter centre stays where floor <= h along ab (sampled at cell/4).
    bool segmentAllowed(P2 a, P2 b, double h) const
    {
        const double len = norm(b - a);
        const int steps = std::max(1, int(std::ceil(len / (0.25 * c))));
        for (int s = 0; s <= steps; ++s)
            if (!centreAllowed(a + (double(s) / steps) * (b - a), h)) return false;
        return true;
    }
};

struct Loop {
    std::vector<P2> pts;  ///< closed polygon, first vertex not repeated, oriented for climb
    bool air = false;     ///< cut outside-in (from the air) rather than inside-out
    double perimeter = 0;
    bool hasLead = false;  ///< lead-in from an air cell
    P2 leadFrom;
    int leadVertex = -1;
    long helixCell = -1;  ///< farthest-from-target cell of the loop's region
    double helixDT = 0;   ///< its distance to the target side, mm
};

struct LevelPlan {
    double z = 0;
    std::vector<Loop> loops;  ///< in cutting order
    std::size_t removable = 0;
};

/// Bilinear interpolation of a per-cell field at p (clamped to the grid).
double bilinear(const std::vector<double>& f, const Context& ctx, P2 p)
{
    const double u = std::clamp((p.x - ctx.x0) / ctx.c, 0.0, double(ctx.nx - 1));
    const double v = std::clamp((p.y - ctx.y0) / ctx.c, 0.0, double(ctx.ny - 1));
    const int i = std::min(int(u), std::max(0, ctx.nx - 2)), j = std::min(int(v), std::max(0, ctx.ny - 2));
    const int i1 = std::min(i + 1, ctx.nx - 1), j1 = std::min(j + 1, ctx.ny - 1);
    const double fu = u - i, fv = v - j;
    auto at = [&](int a, int b) { return f[std::size_t(b) * ctx.nx + std::size_t(a)]; };
    return (1 - fv) * ((1 - fu) * at(i, j) + fu * at(i1, j)) + fv * ((1 - fu) * at(i, j1) + fu * at(i1, j1));
}

/// Closed-polygon Douglas-Peucker keeping only chords that stay in A and no nearer the
/// target side than the first contour (interpolated dT >= s0 along the chord). The second
/// condition keeps the passes of the levels nested: a deeper level's forbidden side only
/// grows, so its passes stay within the band the passes above already cut, and the
/// material standing beside the target side (left at the height of the levels above) is
/// never met by the cutter's shank. A chord that cut a corner towards the target by a
/// fraction of a cell left such a sliver up to 3 mm above the flutes (fresa verify of the
/// kitten, setup 3).
std::vector<P2> simplifyClosed(const std::vector<P2>& pts, double tol, const Context& ctx, double z,
                               const std::vector<double>& dT)
{
    const double sMin = ctx.s0 - 0.01 * ctx.c;
    auto chordOk = [&](P2 a, P2 b) {
        if (!ctx.segmentAllowed(a, b, z)) return false;
        const int steps = std::max(1, int(std::ceil(norm(b - a) / (0.25 * ctx.c))));
        for (int s = 1; s < steps; ++s)
            if (bilinear(dT, ctx, a + (double(s) / steps) * (b - a)) < sMin) return false;
        return true;
    };
    const std::size_t n = pts.size();
    if (n < 4) return pts;
    // Split at vertex 0 and the vertex farthest from it.
    std::size_t far = 0;
    double best = -1;
    for (std::size_t i = 1; i < n; ++i) {
        const double d = norm(pts[i] - pts[0]);
        if (d > best) best = d, far = i;
    }
    std::vector<char> keep(n + 1, 0);
    keep[0] = keep[far] = keep[n] = 1;
    auto at = [&](std::size_t i) { return pts[i % n]; };
    std::vector<std::pair<std::size_t, std::size_t>> stack{{0, far}, {far, n}};
    while (!stack.empty()) {
        const auto [a, b] = stack.back();
        stack.pop_back();
        if (b <= a + 1) continue;
        double dmax = -1;
        std::size_t imax = a + 1;
        for (std::size_t i = a + 1; i < b; ++i) {
            const double d = segmentDistance(at(i), at(a), at(b));
            if (d > dmax) dmax = d, imax = i;
        }
        if (dmax <= tol && chordOk(at(a), at(b))) continue;
        keep[imax] = 1;
        stack.push_back({a, imax});
        stack.push_back({imax, b});
    }
    std::vector<P2> out;
    for (std::size_t i = 0; i < n; ++i)
        if (keep[i]) out.push_back(pts[i]);
    return out;
}

/// Marching squares on `val` (cells, values < level outside the grid) at `level`:
/// closed loops with the higher values on the left, each with one cell inside (>= level).
struct ContourLoop {
    std::vector<P2> pts;
    std::size_t insideCell = 0;
};

class Contourer {
public:
    explicit Contourer(const Context& ctx) : ctx_(ctx), W_(ctx.nx + 2), H_(ctx.ny + 2)
    {
        next_.assign(std::size_t(W_) * H_ * 2, -1);
    }

    /// Squares to examine given as padded lower-left corners I + J*W (I in [0, nx], J in [0, ny]).
    std::vector<ContourLoop> run(const std::vector<double>& val, double level, const std::vector<int>& squares)
    {
        touched_.clear();
        for (int sq : squares) square(val, level, sq % W_, sq / W_);
        std::vector<ContourLoop> loops;
        for (int e : touched_) {
            if (next_[std::size_t(e)] < 0) continue;
            ContourLoop loop;
            loop.insideCell = highCell(val, level, e);
            int cur = e;
            while (next_[std::size_t(cur)] >= 0) {
                loop.pts.push_back(point(val, level, cur));
                const int nx = next_[std::size_t(cur)];
                next_[std::size_t(cur)] = -1;
                cur = nx;
            }
            if (loop.pts.size() >= 3) loops.push_back(std::move(loop));
        }
        return loops;
    }

private:
    double v(const std::vector<double>& val, int I, int J) const
    {
        if (I < 1 || J < 1 || I > ctx_.nx || J > ctx_.ny) return -1.0;
        return val[std::size_t(J - 1) * ctx_.nx + std::size_t(I - 1)];
    }
    int hEdge(int I, int J) const { return 2 * (J * W_ + I); }
    int vEdge(int I, int J) const { return 2 * (J * W_ + I) + 1; }
    void edgeEnds(int e, int& I0, int& J0, int& I1, int& J1) const
    {
        const int base = e / 2;
        I0 = base % W_;
        J0 = base / W_;
        I1 = I0 + ((e & 1) ? 0 : 1);
        J1 = J0 + ((e & 1) ? 1 : 0);
    }
    P2 point(const std::vector<double>& val, double level, int e) const
    {
        int I0, J0, I1, J1;
        edgeEnds(e, I0, J0, I1, J1);
        const double a = v(val, I0, J0), b = v(val, I1, J1);
        const double t = std::clamp((level - a) / (b - a), 0.0, 1.0);
        const P2 p0{ctx_.x0 + (I0 - 1) * ctx_.c, ctx_.y0 + (J0 - 1) * ctx_.c};
        const P2 p1{ctx_.x0 + (I1 - 1) * ctx_.c, ctx_.y0 + (J1 - 1) * ctx_.c};
        return p0 + t * (p1 - p0);
    }
    std::size_t highCell(const std::vector<double>& val, double level, int e) const
    {
        int I0, J0, I1, J1;
        edgeEnds(e, I0, J0, I1, J1);
        const bool firstHigh = v(val, I0, J0) >= level;
        const int I = firstHigh ? I0 : I1, J = firstHigh ? J0 : J1;
        return std::size_t(J - 1) * ctx_.nx + std::size_t(I - 1);
    }
    void link(int from, int to)
    {
        next_[std::size_t(from)] = to;
        touched_.push_back(from);
    }
    void square(const std::vector<double>& val, double level, int I, int J)
    {
        const double c0 = v(val, I, J), c1 = v(val, I + 1, J), c2 = v(val, I + 1, J + 1), c3 = v(val, I, J + 1);
        const bool h[4] = {c0 >= level, c1 >= level, c2 >= level, c3 >= level};
        const int e[4] = {hEdge(I, J), vEdge(I + 1, J), hEdge(I, J + 1), vEdge(I, J)};
        // e[k] joins corner k and corner k+1 (counter-clockwise). A contour leaves the square
        // through a high->low edge and enters it through a low->high one (high on the left).
        int highCount = h[0] + h[1] + h[2] + h[3];
        if (highCount == 0 || highCount == 4) return;
        const bool saddle = highCount == 2 && h[0] == h[2];
        if (!saddle) {
            int hl = -1, lh = -1;
            for (int k = 0; k < 4; ++k) {
                if (h[k] && !h[(k + 1) % 4]) hl = k;
                if (!h[k] && h[(k + 1) % 4]) lh = k;
            }
            link(e[hl], e[lh]);
            return;
        }
        const bool connected = (c0 + c1 + c2 + c3) * 0.25 >= level;
        const int a = h[0] ? 0 : 1;  // the two high->low edges are a and a+2
        for (int r = 0; r < 2; ++r) {
            const int k = (a + 2 * r) % 4;
            link(e[k], connected ? e[(k + 1) % 4] : e[(k + 3) % 4]);
        }
    }

    const Context& ctx_;
    int W_, H_;
    std::vector<int> next_;
    std::vector<int> touched_;
};

struct Node {
    int k = 0;
    std::size_t minCell = 0;
    long helixCell = -1;
    double helixDT = -1;
    int parent = -1;
    std::vector<int> children;
    std::vector<Loop> air, target;
};

/// Phase 1: the contours of one level in cutting order.
LevelPlan planLevel(const Context& ctx, double z, core::Progress& progress)
{
    progress.check();
    LevelPlan plan;
    plan.z = z;
    const std::size_t N = ctx.n();
    const int nx = ctx.nx, ny = ctx.ny;
    std::vector<char> inA(N), mat(N);
    bool anyMat = false;
    for (std::size_t i = 0; i < N; ++i) {
        inA[i] = ctx.floor[i] <= z;
        mat[i] = ctx.top0[i] > z + kEps;
        anyMat = anyMat || mat[i];
        plan.removable += (inA[i] && mat[i]) ? 1 : 0;
    }
    if (!anyMat) return plan;
    std::vector<double> dM, dT, dO;
    edt(mat, nx, ny, dM);
    const double Rc = ctx.R / ctx.c;  // cutter radius in cells
    std::vector<char> inP(N), siteT(N), siteO(N);
    bool anyP = false;
    for (std::size_t i = 0; i < N; ++i) {
        inP[i] = inA[i] && dM[i] <= Rc * Rc;
        siteT[i] = !inA[i];
        siteO[i] = inA[i] && !inP[i];
        anyP = anyP || inP[i];
    }
    if (!anyP) return plan;
    edt(siteT, nx, ny, dT);
    edt(siteO, nx, ny, dO);
    std::vector<double> d(N, 0.0);
    double maxd = 0;
    for (std::size_t idx = 0; idx < N; ++idx) {
        const int i = int(idx % nx), j = int(idx / nx);
        const double border = double(std::min(std::min(i + 1, nx - i), std::min(j + 1, ny - j)));
        dT[idx] = std::min(std::sqrt(dT[idx]), border) * ctx.c;
        dO[idx] = std::sqrt(dO[idx]) * ctx.c;
        if (inP[idx]) d[idx] = std::min(dT[idx], dO[idx]);
        maxd = std::max(maxd, d[idx]);
    }
    if (maxd < ctx.s0) return plan;
    const int K = int(std::floor((maxd - ctx.s0) / ctx.step)) + 1;
    auto level = [&](int k) { return ctx.s0 + k * ctx.step; };

    // Squares bucketed by the contour levels that cross them.
    const int W = nx + 2;
    std::vector<std::vector<int>> buckets(static_cast<std::size_t>(K));
    auto val = [&](int I, int J) -> double {
        if (I < 1 || J < 1 || I > nx || J > ny) return -1.0;
        return d[std::size_t(J - 1) * nx + std::size_t(I - 1)];
    };
    for (int J = 0; J <= ny; ++J) {
        for (int I = 0; I <= nx; ++I) {
            const double a = val(I, J), b = val(I + 1, J), cc = val(I + 1, J + 1), e = val(I, J + 1);
            const double lo = std::min(std::min(a, b), std::min(cc, e)), hi = std::max(std::max(a, b), std::max(cc, e));
            if (hi < ctx.s0) continue;
            // k with lo < s_k <= hi
            int k0 = lo < ctx.s0 ? 0 : int(std::floor((lo - ctx.s0) / ctx.step)) + 1;
            while (k0 > 0 && level(k0 - 1) > lo) --k0;
            while (k0 < K && level(k0) <= lo) ++k0;
            for (int k = k0; k < K && level(k) <= hi; ++k) buckets[std::size_t(k)].push_back(J * W + I);
        }
    }
    std::vector<int> allSquares;
    const bool extras = ctx.step > 0.9 * ctx.R;
    if (extras) {
        allSquares.reserve(std::size_t(nx + 1) * (ny + 1));
        for (int J = 0; J <= ny; ++J)
            for (int I = 0; I <= nx; ++I) allSquares.push_back(J * W + I);
    }

    // Cells by decreasing d for the per-level component labelling.
    std::vector<std::size_t> order;
    for (std::size_t i = 0; i < N; ++i)
        if (d[i] >= ctx.s0) order.push_back(i);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return d[a] > d[b] || (d[a] == d[b] && a < b); });

    struct Comp {
        std::size_t minCell;
        long argT;
        double maxT, maxD;
    };
    auto label = [&](const std::vector<double>& field, double lvl, std::vector<int>& lab, std::vector<Comp>& comps) {
        lab.assign(N, -1);
        comps.clear();
        std::vector<std::size_t> stack;
        for (std::size_t oi = 0; oi < order.size() && field[order[oi]] >= lvl; ++oi) {
            const std::size_t seed = order[oi];
            if (lab[seed] >= 0 || field[seed] < lvl) continue;
            const int id = int(comps.size());
            Comp cp{seed, long(seed), dT[seed], field[seed]};
            lab[seed] = id;
            stack.push_back(seed);
            while (!stack.empty()) {
                const std::size_t q = stack.back();
                stack.pop_back();
                cp.minCell = std::min(cp.minCell, q);
                if (dT[q] > cp.maxT || (dT[q] == cp.maxT && long(q) < cp.argT)) cp.maxT = dT[q], cp.argT = long(q);
                cp.maxD = std::max(cp.maxD, field[q]);
                const int qi = int(q % nx), qj = int(q / nx);
                for (int dj = -1; dj <= 1; ++dj)
                    for (int di = -1; di <= 1; ++di) {
                        const int ii = qi + di, jj = qj + dj;
                        if ((di == 0 && dj == 0) || ii < 0 || jj < 0 || ii >= nx || jj >= ny) continue;
                        const std::size_t r = std::size_t(jj) * nx + ii;
                        if (lab[r] < 0 && field[r] >= lvl) lab[r] = id, stack.push_back(r);
                    }
            }
            comps.push_back(cp);
        }
    };

    Contourer contourer(ctx);
    std::vector<Node> nodes;
    std::vector<int> labPrev, labCur, labExtra;
    std::vector<Comp> compsCur, compsExtra;
    int basePrev = 0;
    auto makeLoop = [&](ContourLoop&& cl) {
        Loop loop;
        loop.pts = simplifyClosed(cl.pts, 0.25 * ctx.c, ctx, z, dT);
        if (loop.pts.size() < 3) loop.pts = std::move(cl.pts);
        int airVotes = 0;
        for (const P2& p : loop.pts) {
            const long idx = ctx.nearest(p);
            if (idx >= 0 && dO[std::size_t(idx)] < dT[std::size_t(idx)]) ++airVotes;
        }
        loop.air = 2 * airVotes > int(loop.pts.size());
        // Marching squares leaves the higher d on the left; the uncut material must be on the
        // right: the higher-d side for air loops (cut outside-in), the lower for target loops.
        if (loop.air) std::reverse(loop.pts.begin(), loop.pts.end());
        for (std::size_t i = 0; i < loop.pts.size(); ++i)
            loop.perimeter += norm(loop.pts[(i + 1) % loop.pts.size()] - loop.pts[i]);
        return loop;
    };
    for (int k = 0; k < K; ++k) {
        progress.check();
        const double s = level(k);
        labPrev.swap(labCur);
        label(d, s, labCur, compsCur);
        const int base = int(nodes.size());
        for (const Comp& cp : compsCur) {
            Node nd;
            nd.k = k;
            nd.minCell = cp.minCell;
            nd.helixCell = cp.argT;
            nd.helixDT = cp.maxT;
            if (k > 0) {
                nd.parent = basePrev + labPrev[cp.minCell];
                nodes[std::size_t(nd.parent)].children.push_back(int(nodes.size()));
            }
            nodes.push_back(std::move(nd));
        }
        for (ContourLoop& cl : contourer.run(d, s, buckets[std::size_t(k)])) {
            const int lab = labCur[cl.insideCell];
            if (lab < 0) continue;
            Node& nd = nodes[std::size_t(base + lab)];
            Loop loop = makeLoop(std::move(cl));
            (loop.air ? nd.air : nd.target).push_back(std::move(loop));
        }
        if (extras) {
            // Midway contour where no contour of the next level exists (ridge coverage).
            const double L = s + 0.5 * ctx.step;
            const double sNext = level(k + 1);
            label(d, L, labExtra, compsExtra);
            std::vector<double> g = d;
            bool any = false;
            for (std::size_t i = 0; i < N; ++i) {
                if (labExtra[i] < 0) continue;
                if (compsExtra[std::size_t(labExtra[i])].maxD >= sNext) g[i] = 0.0;
                else any = true;
            }
            if (any) {
                for (ContourLoop& cl : contourer.run(g, L, allSquares)) {
                    const int lab = labCur[cl.insideCell];
                    if (lab < 0) continue;
                    Node& nd = nodes[std::size_t(base + lab)];
                    Loop loop = makeLoop(std::move(cl));
                    (loop.air ? nd.air : nd.target).push_back(std::move(loop));
                }
            }
        }
        basePrev = base;
    }

    // Lead-ins from air for air loops, helix candidates for all.
    const double leadMax = ctx.D;
    auto prepare = [&](Loop& loop, const Node& nd) {
        loop.helixCell = nd.helixCell;
        loop.helixDT = nd.helixDT;
        if (!loop.air) return;
        int bestV = -1;
        double bestD = leadMax;
        for (std::size_t vi = 0; vi < loop.pts.size(); ++vi) {
            const long idx = ctx.nearest(loop.pts[vi]);
            if (idx >= 0 && dO[std::size_t(idx)] < bestD) bestD = dO[std::size_t(idx)], bestV = int(vi);
        }
        if (bestV < 0) return;
        const P2 p = loop.pts[std::size_t(bestV)];
        const int rad = int(std::ceil((bestD + 2 * ctx.c) / ctx.c));
        const long ci = std::lround((p.x - ctx.x0) / ctx.c), cj = std::lround((p.y - ctx.y0) / ctx.c);
        double best = 1e300;
        long bestCell = -1;
        for (long j = std::max(0L, cj - rad); j <= std::min(long(ny) - 1, cj + rad); ++j)
            for (long i = std::max(0L, ci - rad); i <= std::min(long(nx) - 1, ci + rad); ++i) {
                const std::size_t idx = std::size_t(j) * nx + std::size_t(i);
                if (!siteO[idx]) continue;
                const double dd = norm(ctx.centre(idx) - p);
                if (dd < best) best = dd, bestCell = long(idx);
            }
        if (bestCell < 0) return;
        const P2 from = ctx.centre(std::size_t(bestCell));
        if (!ctx.segmentAllowed(from, p, z)) return;
        loop.hasLead = true;
        loop.leadFrom = from;
        loop.leadVertex = bestV;
    };
    // Depth-first: a node's air loops, then its children, then its target loops.
    std::vector<int> roots;
    for (std::size_t i = 0; i < nodes.size(); ++i)
        if (nodes[i].parent < 0) roots.push_back(int(i));
    auto byMinCell = [&](int a, int b) { return nodes[std::size_t(a)].minCell < nodes[std::size_t(b)].minCell; };
    std::sort(roots.begin(), roots.end(), byMinCell);
    struct Frame {
        int node;
        bool expanded;
    };
    std::vector<Frame> stack;
    for (auto it = roots.rbegin(); it != roots.rend(); ++it) stack.push_back({*it, false});
    while (!stack.empty()) {
        Frame f = stack.back();
        stack.pop_back();
        Node& nd = nodes[std::size_t(f.node)];
        if (!f.expanded) {
            for (Loop& l : nd.air) {
                prepare(l, nd);
                plan.loops.push_back(std::move(l));
            }
            stack.push_back({f.node, true});
            std::vector<int> ch = nd.children;
            std::sort(ch.begin(), ch.end(), byMinCell);
            for (auto it = ch.rbegin(); it != ch.rend(); ++it) stack.push_back({*it, false});
        } else {
            for (Loop& l : nd.target) {
                prepare(l, nd);
                plan.loops.push_back(std::move(l));
            }
        }
    }
    return plan;
}

/// Phase 2: moves of the levels in order, with the remaining material top.
class Linker {
public:
    Linker(const Context& ctx, Toolpath& path) : ctx_(ctx), path_(path), top_(ctx.top0)
    {
        bw_ = std::max(1, int(std::ceil(ctx.nx * ctx.c / ctx.D)) + 1);
        bh_ = std::max(1, int(std::ceil(ctx.ny * ctx.c / ctx.D)) + 1);
    }

    struct Skip {
        P2 at;
        double z;
    };
    std::vector<Skip> skipped;

    /// Returns true when the level received a cut.
    bool level(const LevelPlan& plan, std::size_t& uncutCells)
    {
        z_ = plan.z;
        visited_.assign(std::size_t(bw_) * bh_, {});
        bool cut = false;
        // Contours that could only be entered blind (helix, ramp) wait until their
        // neighbours are cut, in order; when none of the waiting ones can be reached, the
        // first of them is entered blind.
        std::vector<const Loop*> waiting;
        for (const Loop& loop : plan.loops) {
            const int r = cutLoop(loop, false);
            if (r < 0) waiting.push_back(&loop);
            cut = cut || r > 0;
        }
        while (!waiting.empty()) {
            std::vector<const Loop*> still;
            for (const Loop* loop : waiting)
                if (cutLoop(*loop, false) < 0) still.push_back(loop);
            if (still.size() == waiting.size()) {
                cut = cutLoop(*still.front(), true) > 0 || cut;
                still.erase(still.begin());
            } else {
                cut = true;
            }
            waiting.swap(still);
        }
        if (cut) cleanup();
        // Uncut: material cells the cutter could stand on at this level but no pass reached.
        for (std::size_t i = 0; i < ctx_.n(); ++i)
            if (ctx_.floor[i] <= z_ && top_[i] > z_ + kEps) ++uncutCells;
        return cut;
    }

    void finish()
    {
        if (!atClearance_) rapid({cur_.x, cur_.y}, ctx_.in.clearanceZ);
    }

private:
    /// Where the cutter centre goes to clear cell `i`: its centre, or the point nearest to it
    /// at least s0 (the first contour's offset) from the centres of the forbidden cells
    /// (floor > z, or beyond the grid border), within half a cell of it so that the cell is
    /// still cleared. False when there is none: a strip one cell wide is left for the
    /// deeper levels' walls. A centre nearer the forbidden side than the contours of the
    /// levels above would sweep a sliver beside it that those levels never cut; its
    /// material stands up to their heights (fresa verify of the kitten found the shank of
    /// the 3 mm roughing cutter in such a sliver, 0.4 mm high and 0.06 mm thick, more than
    /// the 12 mm flutes above a clean-up cut at a holder cliff).
    bool cleanupTarget(std::size_t i, P2& out) const
    {
        const long ci = long(i % std::size_t(ctx_.nx)), cj = long(i / std::size_t(ctx_.nx));
        const P2 u = ctx_.centre(i);
        std::vector<P2> sites;
        for (long j = cj - 2; j <= cj + 2; ++j)
            for (long ii = ci - 2; ii <= ci + 2; ++ii) {
                const bool outside = ii < 0 || j < 0 || ii >= ctx_.nx || j >= ctx_.ny;
                if (outside || ctx_.floor[std::size_t(j) * ctx_.nx + std::size_t(ii)] > z_)
                    sites.push_back({ctx_.x0 + double(ii) * ctx_.c, ctx_.y0 + double(j) * ctx_.c});
            }
        const double sMin = ctx_.s0 - 1e-9;
        auto clearance = [&](P2 p) {
            double m = 1e300;
            for (const P2& t : sites) m = std::min(m, norm(p - t));
            return m;
        };
        if (clearance(u) >= sMin) {
            out = u;
            return true;
        }
        P2 away;
        for (const P2& t : sites)
            if (norm(u - t) < ctx_.s0) away = away + (1.0 / norm(u - t)) * (u - t);
        const double len = norm(away);
        if (len < 1e-9) return false;
        away = (1.0 / len) * away;
        for (int k = 1; k <= 8; ++k) {
            const P2 p = u + (0.0625 * k * ctx_.c) * away;
            if (clearance(p) >= sMin && ctx_.centreAllowed(p, z_)) {
                out = p;
                return true;
            }
        }
        return false;
    }

    /// Removable cells the contours missed (convex corners at large stepovers, thin
    /// necks): a straight cut from the nearest visited point within D to each of them.
    void cleanup()
    {
        for (std::size_t i = 0; i < ctx_.n(); ++i) {
            if (!(ctx_.floor[i] <= z_ && top_[i] > z_ + kEps)) continue;
            P2 u;
            if (!cleanupTarget(i, u)) continue;
            const int bi = int(std::floor((u.x - ctx_.x0) / ctx_.D)), bj = int(std::floor((u.y - ctx_.y0) / ctx_.D));
            double best = 1e300;
            P2 wBest;
            for (int jj = std::max(0, bj - 1); jj <= std::min(bh_ - 1, bj + 1); ++jj)
                for (int ii = std::max(0, bi - 1); ii <= std::min(bw_ - 1, bi + 1); ++ii)
                    for (const P2& w : visited_[std::size_t(jj) * bw_ + ii]) {
                        const double dd = norm(w - u);
                        if (dd <= ctx_.D && dd < best && ctx_.segmentAllowed(w, u, z_)) best = dd, wBest = w;
                    }
            if (best > ctx_.D) continue;
            travelTo(wBest, z_, z_ + ctx_.par.levelClearance);
            feed(MoveKind::Cut, u, z_);
        }
    }

    // ---- material model
    double maxTopAround(P2 p, double rad) const
    {
        const long ci = std::lround((p.x - ctx_.x0) / ctx_.c), cj = std::lround((p.y - ctx_.y0) / ctx_.c);
        const long r = long(std::ceil(rad / ctx_.c)) + 1;
        double m = -std::numeric_limits<double>::infinity();
        for (long j = std::max(0L, cj - r); j <= std::min(long(ctx_.ny) - 1, cj + r); ++j)
            for (long i = std::max(0L, ci - r); i <= std::min(long(ctx_.nx) - 1, ci + r); ++i) {
                const std::size_t idx = std::size_t(j) * ctx_.nx + std::size_t(i);
                if (top_[idx] <= m) continue;
                if (norm(ctx_.centre(idx) - p) <= rad) m = top_[idx];
            }
        return m;
    }
    /// Lowers the material top to `h` on cells whose centre is within R - cell/8 of ab
    /// (slightly less than the cutter, so the model never claims more than was cut).
    void stamp(P2 a, P2 b, double h)
    {
        const double rad = ctx_.R - 0.125 * ctx_.c;
        const long i0 = std::max(0L, long(std::floor((std::min(a.x, b.x) - rad - ctx_.x0) / ctx_.c)));
        const long i1 = std::min(long(ctx_.nx) - 1, long(std::ceil((std::max(a.x, b.x) + rad - ctx_.x0) / ctx_.c)));
        const long j0 = std::max(0L, long(std::floor((std::min(a.y, b.y) - rad - ctx_.y0) / ctx_.c)));
        const long j1 = std::min(long(ctx_.ny) - 1, long(std::ceil((std::max(a.y, b.y) + rad - ctx_.y0) / ctx_.c)));
        for (long j = j0; j <= j1; ++j)
            for (long i = i0; i <= i1; ++i) {
                const std::size_t idx = std::size_t(j) * ctx_.nx + std::size_t(i);
                if (top_[idx] > h && segmentDistance(ctx_.centre(idx), a, b) <= rad) top_[idx] = h;
            }
    }
    bool freeAt(P2 p, double h) const { return maxTopAround(p, ctx_.R + 0.5 * ctx_.c) <= h + kEps; }
    /// Centre in A and the footprint cleared all along ab at height h.
    bool segmentClear(P2 a, P2 b, double h) const
    {
        if (!ctx_.segmentAllowed(a, b, h)) return false;
        const double len = norm(b - a);
        const int steps = std::max(1, int(std::ceil(len / ctx_.c)));
        for (int s = 0; s <= steps; ++s)
            if (maxTopAround(a + (double(s) / steps) * (b - a), ctx_.R + 1.5 * ctx_.c) > h + kEps) return false;
        return true;
    }

    // ---- emission
    void rapid(P2 p, double h)
    {
        if (!path_.empty() && norm(p - cur_) == 0 && h == curZ_) return;
        path_.add(MoveKind::Rapid, core::Vec3(p.x, p.y, h));
        cur_ = p;
        curZ_ = h;
    }
    void feed(MoveKind kind, P2 p, double h)
    {
        if (norm(p - cur_) == 0 && h == curZ_) return;
        path_.add(kind, core::Vec3(p.x, p.y, h));
        stamp(cur_, p, std::max(curZ_, h));
        if (kind == MoveKind::Cut && h <= z_ + kEps && curZ_ <= z_ + kEps) {
            // Points every D/2 along the cut, so later contours find a stepover start.
            const int steps = std::max(1, int(std::ceil(norm(p - cur_) / (0.5 * ctx_.D))));
            for (int s = 1; s <= steps; ++s) remember(cur_ + (double(s) / steps) * (p - cur_));
        }
        cur_ = p;
        curZ_ = h;
        atClearance_ = false;
    }
    void remember(P2 p)
    {
        const int bi = std::clamp(int(std::floor((p.x - ctx_.x0) / ctx_.D)), 0, bw_ - 1);
        const int bj = std::clamp(int(std::floor((p.y - ctx_.y0) / ctx_.D)), 0, bh_ - 1);
        visited_[std::size_t(bj) * bw_ + bi].push_back(p);
    }

    /// Goes to (q, zArrive): a link at the level, a lifted link, or rapids through the
    /// clearance plane; the footprint at q must be free at hApproach (>= zArrive).
    void travelTo(P2 q, double zArrive, double hApproach)
    {
        const double clear = ctx_.in.clearanceZ;
        // Already there (a clean-up cut continuing from where the last one ended): no move.
        // (It used to retract to the clearance and come back down beside a wall, and the
        // job turned that descent into a plunge-feed move from the top of the stock.)
        if (!atClearance_ && norm(q - cur_) == 0 && std::abs(curZ_ - zArrive) <= kEps) return;
        if (!atClearance_) {
            if (std::abs(curZ_ - zArrive) <= kEps && segmentClear(cur_, q, zArrive)) {
                feed(MoveKind::Link, q, zArrive);
                return;
            }
            const double hl = std::max(curZ_ + ctx_.par.levelClearance, hApproach);
            if (hl < clear && segmentClear(cur_, q, hl)) {
                feed(MoveKind::Link, cur_, hl);
                feed(MoveKind::Link, q, hl);
                if (hl > zArrive) feed(MoveKind::Ramp, q, zArrive);
                return;
            }
            rapid(cur_, clear);
        }
        rapid(q, clear);
        if (hApproach < clear) rapid(q, hApproach);
        feed(MoveKind::Ramp, q, zArrive);
    }

    /// Cuts the loop starting (and ending) at parameter point q on segment `seg`.
    void cutAround(const Loop& loop, std::size_t seg, P2 q)
    {
        const std::size_t n = loop.pts.size();
        for (std::size_t s = 1; s <= n; ++s) feed(MoveKind::Cut, loop.pts[(seg + s) % n], z_);
        feed(MoveKind::Cut, q, z_);
    }
    void cutFromVertex(const Loop& loop, std::size_t v)
    {
        cutAround(loop, v, loop.pts[v]);
    }

    /// 1: cut; 0: skipped (no room for any entry); -1: needs a blind entry and `blind` is false.
    int cutLoop(const Loop& loop, bool blind)
    {
        const std::size_t n = loop.pts.size();
        const double z = z_;
        // (1) stepover from the current position.
        if (!atClearance_ && std::abs(curZ_ - z) <= kEps) {
            double best = 1e300;
            std::size_t bestSeg = 0;
            P2 bestQ;
            for (std::size_t i = 0; i < n; ++i) {
                const P2 a = loop.pts[i], b = loop.pts[(i + 1) % n], ab = b - a;
                const double l2 = dot(ab, ab);
                const double t = l2 > 0 ? std::clamp(dot(cur_ - a, ab) / l2, 0.0, 1.0) : 0.0;
                const P2 q = a + t * ab;
                const double dd = norm(q - cur_);
                if (dd < best) best = dd, bestSeg = i, bestQ = q;
            }
            if (best <= ctx_.D && ctx_.segmentAllowed(cur_, bestQ, z)) {
                feed(MoveKind::Cut, bestQ, z);
                cutAround(loop, bestSeg, bestQ);
                return 1;
            }
        }
        // (1') stepover from a point already visited at this level.
        {
            struct Cand {
                double score;
                std::size_t v;
                P2 w;
            };
            std::vector<Cand> cands;
            for (std::size_t v = 0; v < n; ++v) {
                const P2 q = loop.pts[v];
                const int bi = int(std::floor((q.x - ctx_.x0) / ctx_.D)), bj = int(std::floor((q.y - ctx_.y0) / ctx_.D));
                double bestW = 1e300;
                P2 wBest;
                for (int jj = std::max(0, bj - 1); jj <= std::min(bh_ - 1, bj + 1); ++jj)
                    for (int ii = std::max(0, bi - 1); ii <= std::min(bw_ - 1, bi + 1); ++ii)
                        for (const P2& w : visited_[std::size_t(jj) * bw_ + ii]) {
                            const double dd = norm(w - q);
                            if (dd <= ctx_.D && dd < bestW) bestW = dd, wBest = w;
                        }
                if (bestW <= ctx_.D)
                    cands.push_back({(atClearance_ ? 0.0 : norm(wBest - cur_)) + bestW, v, wBest});
            }
            std::sort(cands.begin(), cands.end(),
                      [](const Cand& a, const Cand& b) { return a.score < b.score || (a.score == b.score && a.v < b.v); });
            for (std::size_t ci = 0; ci < std::min<std::size_t>(cands.size(), 8); ++ci) {
                if (!ctx_.segmentAllowed(cands[ci].w, loop.pts[cands[ci].v], z)) continue;
                travelTo(cands[ci].w, z, z + ctx_.par.levelClearance);
                feed(MoveKind::Cut, loop.pts[cands[ci].v], z);
                cutFromVertex(loop, cands[ci].v);
                return 1;
            }
        }
        // (2) a vertex where the footprint is already free.
        {
            long bestV = -1;
            double best = 1e300;
            for (std::size_t v = 0; v < n; ++v) {
                if (!freeAt(loop.pts[v], z)) continue;
                const double dd = atClearance_ ? double(v) : norm(loop.pts[v] - cur_);
                if (dd < best) best = dd, bestV = long(v);
            }
            if (bestV >= 0) {
                travelTo(loop.pts[std::size_t(bestV)], z, z + ctx_.par.levelClearance);
                cutFromVertex(loop, std::size_t(bestV));
                return 1;
            }
        }
        // (3) lead-in from air.
        if (loop.hasLead) {
            travelTo(loop.leadFrom, z, z + ctx_.par.levelClearance);
            feed(MoveKind::Cut, loop.pts[std::size_t(loop.leadVertex)], z);
            cutFromVertex(loop, std::size_t(loop.leadVertex));
            return 1;
        }
        if (!blind) return -1;
        // (4) helix at the region's farthest point from the target.
        if (loop.helixCell >= 0 && loop.helixDT >= ctx_.helixR + ctx_.c) {
            const P2 h = ctx_.centre(std::size_t(loop.helixCell));
            const P2 p0 = h + P2{ctx_.helixR, 0.0};
            // The loop vertex to step over to after the helix.
            std::vector<std::pair<double, std::size_t>> byDist;
            for (std::size_t v = 0; v < n; ++v) byDist.push_back({norm(loop.pts[v] - p0), v});
            std::sort(byDist.begin(), byDist.end());
            long target = -1;
            for (std::size_t i = 0; i < std::min<std::size_t>(byDist.size(), 16); ++i)
                if (ctx_.segmentAllowed(p0, loop.pts[byDist[i].second], z)) {
                    target = long(byDist[i].second);
                    break;
                }
            if (target >= 0) {
                const double footTop = maxTopAround(h, ctx_.helixR + ctx_.R + 0.5 * ctx_.c);
                const double hStart = std::max(footTop, z) + kAirGap;
                travelTo(p0, hStart, std::max(footTop, z) + ctx_.par.levelClearance);
                helix(h, hStart);
                feed(MoveKind::Cut, loop.pts[std::size_t(target)], z);
                cutFromVertex(loop, std::size_t(target));
                return 1;
            }
        }
        // (5) ramp along the contour itself.
        if (loop.perimeter >= 2 * ctx_.D) {
            std::size_t v0 = 0;
            if (!atClearance_) {
                double best = 1e300;
                for (std::size_t v = 0; v < n; ++v)
                    if (norm(loop.pts[v] - cur_) < best) best = norm(loop.pts[v] - cur_), v0 = v;
            }
            double footTop = z;
            for (std::size_t v = 0; v < n; ++v) {
                const P2 a = loop.pts[v], b = loop.pts[(v + 1) % n];
                const int steps = std::max(1, int(std::ceil(norm(b - a) / ctx_.c)));
                for (int s = 0; s <= steps; ++s)
                    footTop = std::max(footTop, maxTopAround(a + (double(s) / steps) * (b - a), ctx_.R + 0.5 * ctx_.c));
            }
            const double hStart = footTop + kAirGap;
            travelTo(loop.pts[v0], hStart, footTop + ctx_.par.levelClearance);
            // Descend along the loop at the ramp angle, then go once around at the level.
            double h = hStart;
            std::size_t seg = v0;
            P2 at = loop.pts[v0];
            while (h > z + kEps) {
                const P2 b = loop.pts[(seg + 1) % n];
                const double len = norm(b - at);
                const double drop = len * ctx_.tanA;
                if (h - drop <= z) {
                    const double t = len > 0 ? (h - z) / drop : 1.0;
                    at = at + t * (b - at);
                    feed(MoveKind::Ramp, at, z);
                    h = z;
                    break;
                }
                h -= drop;
                feed(MoveKind::Ramp, b, h);
                at = b;
                seg = (seg + 1) % n;
            }
            cutAround(loop, seg, at);
            return 1;
        }
        // (6) no room for any entry.
        skipped.push_back({loop.pts[0], z});
        return 0;
    }

    /// Counter-clockwise helix (climb in a pocket) around c from hStart down to the level,
    /// then at least one full circle at the level; starts and ends at c + (r, 0).
    void helix(P2 c, double hStart)
    {
        const double r = ctx_.helixR, twoPi = 2 * std::numbers::pi;
        // Chords with a sagitta of at most kHelixSagitta: the inscribed polygon stays inside
        // the helix circle (so inside A), and the bore is at most that much narrower.
        const double maxStep = 2 * std::acos(std::max(-1.0, 1.0 - kHelixSagitta / r));
        const int perTurn = std::max(16, int(std::ceil(twoPi / maxStep)));
        const double dA = twoPi / perTurn;
        const double drop = 2 * r * std::sin(0.5 * dA) * ctx_.tanA;  // per full chord
        auto on = [&](double a) { return c + P2{r * std::cos(a), r * std::sin(a)}; };
        double h = hStart, a = 0.0;
        while (h > z_ + kEps) {
            if (h - drop <= z_) {
                // Partial last chord: its chord is at least frac * the full chord (sin is
                // concave), so the slope stays within the ramp angle.
                a += (h - z_) / drop * dA;
                h = z_;
            } else {
                a += dA;
                h -= drop;
            }
            feed(MoveKind::Ramp, on(a), h);
        }
        // Flatten the bottom: once around, then on to the start angle.
        const double aEnd = twoPi * (std::ceil(a / twoPi - 1e-12) + 1.0);
        const int steps = int(std::ceil((aEnd - a) / dA - 1e-9));
        for (int s = 1; s < steps; ++s) feed(MoveKind::Cut, on(a + (aEnd - a) * s / steps), z_);
        feed(MoveKind::Cut, c + P2{r, 0.0}, z_);
    }

    const Context& ctx_;
    Toolpath& path_;
    std::vector<double> top_;
    P2 cur_;
    double curZ_ = 0;
    bool atClearance_ = true;
    double z_ = 0;
    int bw_ = 1, bh_ = 1;
    std::vector<std::vector<P2>> visited_;
};

void checkGrid(const HeightGrid& g, const char* name)
{
    if (g.nx <= 0 || g.ny <= 0 || !(g.cell > 0) || !std::isfinite(g.cell) || !std::isfinite(g.x0) ||
        !std::isfinite(g.y0)) {
        throw core::InputError(std::string("roughing: the ") + name + " grid is empty or has a bad geometry (nx " +
                               std::to_string(g.nx) + ", ny " + std::to_string(g.ny) + ", cell " +
                               core::formatNumber(g.cell) + " mm)");
    }
    if (g.z.size() != std::size_t(g.nx) * std::size_t(g.ny)) {
        throw core::InputError(std::string("roughing: the ") + name + " grid holds " + std::to_string(g.z.size()) +
                               " values, expected nx * ny = " + std::to_string(std::size_t(g.nx) * g.ny));
    }
}

std::string fmt(double v)
{
    std::ostringstream os;
    os.imbue(std::locale::classic());
    os.setf(std::ios::fixed);
    os.precision(2);
    os << v;
    return os.str();
}

} // namespace

RoughingResult runRoughing(const RoughingInput& input, const RoughingParams& params, core::Progress& progress)
{
    roughingParamTable().validate(params, "roughing");
    if (!(params.stepdown > 0) || !(params.stepover > 0) || !(params.rampAngleDeg > 0) ||
        !(params.helixDiameter > 0) || !(params.levelClearance > 0))
        throw core::UsageError("roughing: stepdown, stepover, ramp angle, helix diameter and level clearance must be > 0");
    checkGrid(input.stockTop, "stock top");
    checkGrid(input.floor, "floor");
    const HeightGrid& st = input.stockTop;
    const HeightGrid& fl = input.floor;
    if (st.nx != fl.nx || st.ny != fl.ny || st.cell != fl.cell || st.x0 != fl.x0 || st.y0 != fl.y0) {
        throw core::InputError("roughing: the stock top grid (" + std::to_string(st.nx) + " x " +
                               std::to_string(st.ny) + " cells of " + core::formatNumber(st.cell) + " mm at " +
                               core::formatNumber(st.x0) + ", " + core::formatNumber(st.y0) +
                               ") and the floor grid (" + std::to_string(fl.nx) + " x " + std::to_string(fl.ny) +
                               " cells of " + core::formatNumber(fl.cell) + " mm at " + core::formatNumber(fl.x0) +
                               ", " + core::formatNumber(fl.y0) + ") differ");
    }
    if (!(input.toolDiameter > 0) || !std::isfinite(input.toolDiameter))
        throw core::InputError("roughing: the tool diameter " + core::formatNumber(input.toolDiameter) + " mm is not positive");
    if (input.toolDiameter < 4 * st.cell)
        throw core::InputError("roughing: the grid cell " + core::formatNumber(st.cell) +
                               " mm is too coarse for a " + core::formatNumber(input.toolDiameter) +
                               " mm cutter (at most a quarter of the diameter)");
    if (!(input.fluteLength > 0) || !std::isfinite(input.fluteLength))
        throw core::InputError("roughing: the flute length " + core::formatNumber(input.fluteLength) + " mm is not positive");
    if (!std::isfinite(input.clearanceZ)) throw core::InputError("roughing: the clearance Z is not finite");
    if (params.stepdown > input.fluteLength)
        throw core::UsageError("roughing: --stepdown " + core::formatNumber(params.stepdown) +
                               " mm exceeds the flute length " + core::formatNumber(input.fluteLength) + " mm");

    const std::size_t N = st.z.size();
    double zTop = -std::numeric_limits<double>::infinity(), zFloorMin = std::numeric_limits<double>::infinity();
    double floorMax = -std::numeric_limits<double>::infinity();
    for (std::size_t i = 0; i < N; ++i) {
        const double t = st.z[i], f = fl.z[i];
        if (std::isnan(t) || t == std::numeric_limits<double>::infinity())
            throw core::InputError("roughing: stock top at cell (" + std::to_string(i % st.nx) + ", " +
                                   std::to_string(i / st.nx) + ") is " + (std::isnan(t) ? "NaN" : "+infinity"));
        if (std::isnan(f))
            throw core::InputError("roughing: floor at cell (" + std::to_string(i % st.nx) + ", " +
                                   std::to_string(i / st.nx) + ") is NaN");
        if (std::isfinite(t)) zTop = std::max(zTop, t);
        if (std::isfinite(f)) zFloorMin = std::min(zFloorMin, f), floorMax = std::max(floorMax, f);
    }
    if (std::isfinite(zTop) && zTop > input.clearanceZ)
        throw core::InputError("roughing: the stock top reaches " + core::formatNumber(zTop) +
                               " mm, above the clearance Z " + core::formatNumber(input.clearanceZ) + " mm");
    if (std::isfinite(floorMax) && floorMax > input.clearanceZ)
        throw core::InputError("roughing: the floor reaches " + core::formatNumber(floorMax) +
                               " mm, above the clearance Z " + core::formatNumber(input.clearanceZ) + " mm");

    RoughingResult result;
    progress.report(0.0, "roughing levels");
    if (!std::isfinite(zTop)) {
        result.warnings.push_back("roughing: the stock holds no material; nothing to rough");
        return result;
    }
    const double R = 0.5 * input.toolDiameter;
    const double c = st.cell;
    double zBottom = zFloorMin;
    if (!std::isfinite(zBottom)) {
        zBottom = zTop - input.fluteLength;
        result.warnings.push_back("roughing: no floor bounds the depth; roughing down to the flute length, z = " +
                                  fmt(zBottom) + " mm");
    }
    if (zBottom >= zTop - kEps) return result;

    // Candidate levels: by stepdown from the top, the last at the lowest floor, plus plateaus.
    std::vector<double> levels;
    for (int i = 1;; ++i) {
        const double zl = zTop - i * params.stepdown;
        if (zl <= zBottom + 1e-9) break;
        levels.push_back(zl);
    }
    levels.push_back(zBottom);
    {
        // Flat patches only: a cell counts when its four neighbours have the same floor.
        std::vector<double> fin;
        for (int j = 1; j + 1 < fl.ny; ++j)
            for (int i = 1; i + 1 < fl.nx; ++i) {
                const std::size_t k = std::size_t(j) * fl.nx + i;
                const double f = fl.z[k];
                if (!std::isfinite(f) || f <= zBottom || f >= zTop) continue;
                if (std::abs(fl.z[k - 1] - f) <= 1e-6 && std::abs(fl.z[k + 1] - f) <= 1e-6 &&
                    std::abs(fl.z[k - fl.nx] - f) <= 1e-6 && std::abs(fl.z[k + fl.nx] - f) <= 1e-6)
                    fin.push_back(f);
            }
        std::sort(fin.begin(), fin.end());
        const double minCells = 0.25 * input.toolDiameter * input.toolDiameter / (c * c);
        for (std::size_t a = 0; a < fin.size();) {
            std::size_t b = a;
            while (b + 1 < fin.size() && fin[b + 1] - fin[a] <= 1e-6) ++b;
            if (double(b - a + 1) >= minCells) levels.push_back(fin[a]);
            a = b + 1;
        }
        std::sort(levels.begin(), levels.end(), std::greater<>());
        std::vector<double> merged;
        for (double zl : levels)
            if (merged.empty() || merged.back() - zl > 1e-4) merged.push_back(zl);
            else merged.back() = std::min(merged.back(), zl);
        levels.swap(merged);
    }

    // Flute length: the highest material within R of A at each level.
    const int nx = st.nx, ny = st.ny;
    auto highestCut = [&](double z, std::size_t* removable) {
        std::vector<char> site(N);
        for (std::size_t i = 0; i < N; ++i) site[i] = fl.z[i] <= z;
        std::vector<double> dA;
        edt(site, nx, ny, dA);
        const double r2 = (R / c) * (R / c);
        double m = -std::numeric_limits<double>::infinity();
        std::size_t rem = 0;
        for (std::size_t i = 0; i < N; ++i)
            if (st.z[i] > z + kEps) {
                if (dA[i] <= r2) m = std::max(m, st.z[i]);
                if (site[i]) ++rem;
            }
        if (removable) *removable = rem;
        return m;
    };
    std::vector<double> highest(levels.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, levels.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) {
            progress.check();
            highest[i] = highestCut(levels[i], nullptr);
        }
    });
    std::size_t droppedCells = 0;
    for (std::size_t i = 0; i < levels.size(); ++i) {
        if (highest[i] - levels[i] <= input.fluteLength + 1e-9) continue;
        const double limit = highest[i] - input.fluteLength;
        const double prev = i > 0 ? levels[i - 1] : zTop;
        for (std::size_t j = i; j < levels.size(); ++j) {
            std::size_t rem = 0;
            highestCut(levels[j], &rem);
            droppedCells += rem;
        }
        const std::size_t dropped = levels.size() - i;
        levels.resize(i);
        if (limit < prev - 1e-3 && highestCut(limit, nullptr) - limit <= input.fluteLength + 1e-9) levels.push_back(limit);
        result.warnings.push_back("roughing: the tool's reach below the material (" + fmt(input.fluteLength) +
                                  " mm: flute length or stick-out) limits the depth to z = " + fmt(levels.empty() ? prev : levels.back()) +
                                  " mm; " + std::to_string(dropped) + " deeper level(s) down to z = " + fmt(zBottom) +
                                  " mm are not roughed");
        break;
    }

    const Context ctx{input,
                      params,
                      nx,
                      ny,
                      st.x0,
                      st.y0,
                      c,
                      R,
                      input.toolDiameter,
                      params.stepover * input.toolDiameter,
                      1.25 * c,
                      0.5 * params.helixDiameter * input.toolDiameter,
                      std::tan(params.rampAngleDeg * std::numbers::pi / 180.0),
                      st.z,
                      fl.z};

    std::vector<LevelPlan> plans(levels.size());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, levels.size(), 1), [&](const tbb::blocked_range<std::size_t>& r) {
        for (std::size_t i = r.begin(); i != r.end(); ++i) plans[i] = planLevel(ctx, levels[i], progress);
    });
    progress.report(0.6, "roughing links");

    Linker linker(ctx, result.path);
    std::size_t uncutCells = droppedCells;
    for (std::size_t i = 0; i < plans.size(); ++i) {
        if (linker.level(plans[i], uncutCells)) ++result.levels;
        progress.report(0.6 + 0.4 * double(i + 1) / double(plans.size()), "roughing links");
    }
    linker.finish();
    result.uncutArea = double(uncutCells) * c * c;
    result.cutLength = result.path.length(MoveKind::Cut);
    if (!linker.skipped.empty()) {
        std::vector<double> zs;
        for (const auto& s : linker.skipped) zs.push_back(s.z);
        std::sort(zs.begin(), zs.end());
        zs.erase(std::unique(zs.begin(), zs.end()), zs.end());
        const auto& f = linker.skipped.front();
        result.warnings.push_back("roughing: skipped " + std::to_string(linker.skipped.size()) +
                                  " contour(s) on " + std::to_string(zs.size()) +
                                  " level(s) with no room for a helix (diameter " +
                                  fmt(2 * ctx.helixR) + " mm) or a ramp entry, first at x = " + fmt(f.at.x) +
                                  ", y = " + fmt(f.at.y) + ", z = " + fmt(f.z) + " mm");
    }
    progress.report(1.0, "roughing");
    return result;
}

} // namespace fresa::cam
