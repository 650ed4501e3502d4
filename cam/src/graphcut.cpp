// Fresa — Potts-model alpha-expansion [BVZ01] on Boykov-Kolmogorov max-flow (CGAL's
// MaxFlow implementation, GPL-3.0-or-later like Fresa). Seed A.3.3.
//
// SPDX-License-Identifier: GPL-3.0-or-later
#include "graphcut.hpp"

// CGAL wraps Kolmogorov's MAXFLOW (graph.h) in namespace ::MaxFlow; this header is the
// documented way in (Alpha_expansion_MaxFlow_tag). Only this file includes it.
#include <CGAL/boost/graph/Alpha_expansion_MaxFlow_tag.h>

#include <tbb/parallel_invoke.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace fresa::cam::detail {

namespace {

/// Per-node candidate list (the transpose of the per-label lists), for cost look-ups.
struct NodeCandidates {
    std::vector<std::size_t> start;
    std::vector<int> label;
    std::vector<double> cost;

    explicit NodeCandidates(const PottsProblem& pb) : start(pb.nodeCount + 1, 0)
    {
        for (std::size_t i = 0; i < pb.labelNode.size(); ++i) ++start[pb.labelNode[i] + 1];
        for (std::size_t n = 0; n < pb.nodeCount; ++n) start[n + 1] += start[n];
        label.resize(pb.labelNode.size());
        cost.resize(pb.labelNode.size());
        std::vector<std::size_t> fill(start.begin(), start.end() - 1);
        for (int l = 0; l < pb.labelCount; ++l) {
            for (std::size_t i = pb.labelStart[l]; i < pb.labelStart[l + 1]; ++i) {
                const std::size_t at = fill[pb.labelNode[i]]++;
                label[at] = l; // ascending per node, since l ascends
                cost[at] = pb.labelCost[i];
            }
        }
    }

    /// D(n, l), or +infinity when n cannot take l; 0 for a fixed label (>= labelCount).
    double data(std::size_t n, int l, int labelCount) const
    {
        if (l >= labelCount) return 0.0;
        const auto b = label.begin() + static_cast<std::ptrdiff_t>(start[n]);
        const auto e = label.begin() + static_cast<std::ptrdiff_t>(start[n + 1]);
        const auto it = std::lower_bound(b, e, l);
        if (it == e || *it != l) return std::numeric_limits<double>::infinity();
        return cost[static_cast<std::size_t>(it - label.begin())];
    }
};

double energyWith(const PottsProblem& pb, const NodeCandidates& cand, std::span<const int> labels)
{
    double data = 0.0, smooth = 0.0;
    for (std::size_t n = 0; n < pb.nodeCount; ++n) {
        data += cand.data(n, labels[n], pb.labelCount);
        for (std::size_t k = pb.adjStart[n]; k < pb.adjStart[n + 1]; ++k) {
            const std::uint32_t q = pb.adjNode[k];
            if (q > n && labels[q] != labels[n]) smooth += pb.adjWeight[k];
        }
    }
    return data + smooth;
}

} // namespace

double pottsEnergy(const PottsProblem& problem, std::span<const int> labels)
{
    return energyWith(problem, NodeCandidates(problem), labels);
}

namespace {

/// Distance between two movable labels in their cyclic order; labelCount (farther than
/// any) when one of them is a fixed label.
int labelDistance(int a, int b, int labelCount)
{
    if (a >= labelCount || b >= labelCount) return labelCount;
    const int d = a > b ? a - b : b - a;
    return std::min(d, labelCount - d);
}

/// The optimal alpha-expansion move from a labelling (Kolmogorov-Zabih construction).
struct Move {
    int alpha = -1;
    std::vector<std::uint32_t> switched; ///< nodes that take alpha, ascending
    std::vector<int> previous;           ///< their labels before the move
    double delta = 0.0;                  ///< exact energy change
};

/// One worker's scratch buffers. prepare() selects the free nodes of an expansion and
/// compute() solves it; both only read the shared state.
class Expander {
public:
    Expander(const PottsProblem& pb, const NodeCandidates& cand)
        : pb_(pb), cand_(cand), graphNode_(pb.nodeCount, -1), isSwitched_(pb.nodeCount, 0), band_(pb.nodeCount, 0)
    {
    }

    /// Free nodes of alpha's expansion: those that can take alpha and do not hold it; with
    /// near >= 0 only those holding a label within `near` of alpha (cyclic order) or
    /// lying within `rings` rings of a node holding alpha. Every other node is fixed.
    void prepare(int alpha, const std::vector<int>& labels, int near, int rings)
    {
        for (const std::uint32_t p : freeNodes_) graphNode_[p] = -1;
        freeNodes_.clear();
        entries_.clear();
        alpha_ = alpha;
        const int L = pb_.labelCount;
        const std::size_t b = pb_.labelStart[alpha], e = pb_.labelStart[alpha + 1];
        const bool useBand = near >= 0 && rings > 0;
        if (useBand) {
            ++stamp_;
            frontier_.clear();
            for (std::size_t i = b; i < e; ++i) {
                const std::uint32_t p = pb_.labelNode[i];
                if (labels[p] == alpha) {
                    band_[p] = stamp_;
                    frontier_.push_back(p);
                }
            }
            for (int r = 0; r < rings && !frontier_.empty(); ++r) {
                next_.clear();
                for (const std::uint32_t p : frontier_)
                    for (std::size_t k = pb_.adjStart[p]; k < pb_.adjStart[p + 1]; ++k) {
                        const std::uint32_t q = pb_.adjNode[k];
                        if (band_[q] != stamp_) {
                            band_[q] = stamp_;
                            next_.push_back(q);
                        }
                    }
                frontier_.swap(next_);
            }
        }
        for (std::size_t i = b; i < e; ++i) {
            const std::uint32_t p = pb_.labelNode[i];
            const int lp = labels[p];
            if (lp == alpha) continue;
            if (near >= 0 && labelDistance(lp, alpha, L) > near && !(useBand && band_[p] == stamp_)) continue;
            graphNode_[p] = static_cast<int>(freeNodes_.size());
            freeNodes_.push_back(p);
            entries_.push_back(i);
        }
    }

    bool empty() const { return freeNodes_.empty(); }

    /// Whether a prepared node or a neighbour of one changed after `since`.
    bool changedSince(long since, const std::vector<long>& changedAt) const
    {
        for (const std::uint32_t p : freeNodes_) {
            if (changedAt[p] > since) return true;
            for (std::size_t k = pb_.adjStart[p]; k < pb_.adjStart[p + 1]; ++k)
                if (changedAt[pb_.adjNode[k]] > since) return true;
        }
        return false;
    }

    /// Whether applying `move` may change what prepare() + compute() give for this
    /// expansion (its free set or the labels it reads).
    bool affectedBy(const Move& move, int near) const
    {
        const int L = pb_.labelCount;
        if (move.switched.empty()) return false;
        if (near >= 0 && labelDistance(move.alpha, alpha_, L) <= near) return true;
        for (std::size_t s = 0; s < move.switched.size(); ++s) {
            const std::uint32_t p = move.switched[s];
            const int old = move.previous[s];
            if (old == alpha_ || (near >= 0 && labelDistance(old, alpha_, L) <= near)) return true;
            if (graphNode_[p] >= 0) return true;
            for (std::size_t k = pb_.adjStart[p]; k < pb_.adjStart[p + 1]; ++k)
                if (graphNode_[pb_.adjNode[k]] >= 0) return true;
        }
        return false;
    }

    void compute(const std::vector<int>& labels, const std::vector<double>& current, Move& move)
    {
        const int alpha = alpha_;
        move.alpha = alpha;
        move.switched.clear();
        move.previous.clear();
        move.delta = 0.0;
        if (freeNodes_.empty()) return;
        // Free nodes become graph nodes; every other node keeps its label, so its edges to
        // free nodes become unary terms. SOURCE side = keep the label, SINK side = switch
        // to alpha.
        keepCost_.resize(freeNodes_.size());
        switchCost_.resize(freeNodes_.size());
        for (std::size_t i = 0; i < freeNodes_.size(); ++i) {
            keepCost_[i] = current[freeNodes_[i]];
            switchCost_[i] = pb_.labelCost[entries_[i]];
        }
        MaxFlow::Graph graph;
        ids_.resize(freeNodes_.size());
        for (std::size_t i = 0; i < freeNodes_.size(); ++i) ids_[i] = graph.add_node();
        for (std::size_t i = 0; i < freeNodes_.size(); ++i) {
            const std::uint32_t p = freeNodes_[i];
            const int lp = labels[p];
            for (std::size_t k = pb_.adjStart[p]; k < pb_.adjStart[p + 1]; ++k) {
                const std::uint32_t q = pb_.adjNode[k];
                const double w = pb_.adjWeight[k];
                const int lq = labels[q];
                const int j = graphNode_[q];
                if (j < 0) {
                    // q fixed: keep pays V(lp, lq), switch pays V(alpha, lq).
                    if (lp != lq) keepCost_[i] += w;
                    if (lq != alpha) switchCost_[i] += w;
                } else if (q > p) {
                    // Both free, E(keep,keep) = A = V(lp, lq), E(keep,switch) =
                    // E(switch,keep) = w, E(switch,switch) = 0. Kolmogorov-Zabih:
                    // E = A + (w - A) x_p - w x_q + (2w - A)(1 - x_p) x_q.
                    const double a = lp != lq ? w : 0.0;
                    switchCost_[i] += w - a;
                    keepCost_[static_cast<std::size_t>(j)] += w;
                    graph.add_edge(ids_[i], ids_[static_cast<std::size_t>(j)], 2.0 * w - a, 0.0);
                }
            }
        }
        // A SINK-side node cuts its source arc (pays cap_source), a SOURCE-side one its
        // sink arc.
        for (std::size_t i = 0; i < freeNodes_.size(); ++i) graph.add_tweights(ids_[i], switchCost_[i], keepCost_[i]);
        graph.maxflow();

        for (std::size_t i = 0; i < freeNodes_.size(); ++i) {
            if (graph.what_segment(ids_[i]) == MaxFlow::Graph::SINK) {
                move.switched.push_back(freeNodes_[i]);
                move.previous.push_back(labels[freeNodes_[i]]);
                isSwitched_[freeNodes_[i]] = 1;
            }
        }
        // Exact energy change of the move, evaluated on the labels (not on the flow,
        // whose constant terms accumulate round-off).
        for (const std::uint32_t p : move.switched) {
            move.delta += cand_.data(p, alpha, pb_.labelCount) - current[p];
            for (std::size_t k = pb_.adjStart[p]; k < pb_.adjStart[p + 1]; ++k) {
                const std::uint32_t q = pb_.adjNode[k];
                if (isSwitched_[q] && q < p) continue; // count a switched pair once
                const int newQ = isSwitched_[q] ? alpha : labels[q];
                const double before = labels[p] != labels[q] ? pb_.adjWeight[k] : 0.0;
                const double after = alpha != newQ ? pb_.adjWeight[k] : 0.0;
                move.delta += after - before;
            }
        }
        for (const std::uint32_t p : move.switched) isSwitched_[p] = 0;
    }

private:
    const PottsProblem& pb_;
    const NodeCandidates& cand_;
    int alpha_ = -1;
    std::vector<int> graphNode_; ///< index among freeNodes_, -1 for a fixed node
    std::vector<char> isSwitched_;
    std::vector<std::uint32_t> band_; ///< == stamp_: within the rings of alpha's region
    std::uint32_t stamp_ = 0;
    std::vector<std::uint32_t> freeNodes_, frontier_, next_;
    std::vector<std::size_t> entries_; ///< per free node, its index into alpha's label list
    std::vector<double> keepCost_, switchCost_;
    std::vector<MaxFlow::Graph::node_id> ids_;
};

} // namespace

ExpansionStats alphaExpansion(const PottsProblem& pb, std::vector<int>& labels, const ExpansionOptions& options,
                              core::Progress& progress, double begin, double end)
{
    const NodeCandidates cand(pb);
    const int L = pb.labelCount;
    const std::size_t N = pb.nodeCount;
    const int near = options.nearLabels;
    const int step = std::max(1, options.coarseStep);

    // Coarse start: every movable node takes its cheapest label among the coarse ones
    // (when it can take one), a far smoother labelling than the per-node minimum.
    if (step > 1 && options.coarseStart) {
        for (std::size_t n = 0; n < N; ++n) {
            if (labels[n] >= L) continue;
            int best = -1;
            double bestCost = 0.0;
            for (std::size_t k = cand.start[n]; k < cand.start[n + 1]; ++k) {
                if (cand.label[k] % step != 0) continue;
                if (best < 0 || cand.cost[k] < bestCost) {
                    best = cand.label[k];
                    bestCost = cand.cost[k];
                }
            }
            if (best >= 0) labels[n] = best;
        }
    }

    std::vector<double> current(N); // D(n, labels[n])
    for (std::size_t n = 0; n < N; ++n) current[n] = cand.data(n, labels[n], L);
    double energy = energyWith(pb, cand, labels);

    // Change tracking: an expansion depends only on its free set and the labels of the
    // free nodes and their neighbours. The free set (prepare()) changes only when a node
    // takes or leaves a label within `near` of alpha (nearTouched). When neither changed
    // since alpha's last expansion, that expansion would return the same (optimal, so
    // idempotent) move, and it is skipped.
    std::vector<long> changedAt(N, 0);
    std::vector<long> expandedAt(static_cast<std::size_t>(L), -1);
    std::vector<long> nearTouched(static_cast<std::size_t>(L), 0);
    long clock = 0;
    auto touchNear = [&](int l) {
        if (l >= L || near < 0) return;
        for (int d = -std::min(near, L); d <= std::min(near, L); ++d) nearTouched[static_cast<std::size_t>(((l + d) % L + L) % L)] = clock;
    };
    auto dirty = [&](const Expander& ex, int alpha, int phaseNear) {
        if (ex.empty()) return false; // nothing can switch
        if (expandedAt[alpha] < 0) return true;
        if (phaseNear >= 0 && nearTouched[alpha] > expandedAt[alpha]) return true;
        return ex.changedSince(expandedAt[alpha], changedAt);
    };

    Expander first(pb, cand), second(pb, cand);
    Move moveA, moveB;
    ExpansionStats stats;
    bool improved = false;
    auto apply = [&](const Move& move) {
        const double tolerance = 1e-10 * std::max(1.0, std::abs(energy));
        if (!(move.delta < -tolerance)) return false;
        int lastOld = -1;
        for (std::size_t s = 0; s < move.switched.size(); ++s) {
            const std::uint32_t p = move.switched[s];
            labels[p] = move.alpha;
            current[p] = cand.data(p, move.alpha, L);
            changedAt[p] = clock;
            if (move.previous[s] != lastOld) touchNear(lastOld = move.previous[s]);
        }
        touchNear(move.alpha);
        energy += move.delta;
        improved = true;
        return true;
    };

    // One phase: sweeps over `order` until a sweep lowers the energy by less than
    // minGain x energy. Labels are expanded in the order order[0], order[h], order[1],
    // order[h + 1], ... (h = ceil(size / 2)): with the orders used (all labels, or every
    // step-th) the pair is a direction and its opposite, which can rarely take the same
    // face (n . d < 0 and n . -d < 0 exclude each other), so the pair's two max-flows run
    // on the two cores from the same labelling. The second move is kept only when the
    // first one changed nothing it reads or selects; otherwise it is recomputed on the
    // updated labels. The result is therefore exactly the serial result in that order,
    // whatever the thread count.
    auto phase = [&](const std::vector<int>& order, int phaseNear, int rings, int maxSweeps, double from, double to) {
        const int n = static_cast<int>(order.size());
        const int half = (n + 1) / 2;
        for (int sweep = 0; sweep < maxSweeps; ++sweep) {
            improved = false;
            const double before = energy;
            for (int i = 0; i < half; ++i) {
                const int a = order[static_cast<std::size_t>(i)];
                const int b = i + half < n ? order[static_cast<std::size_t>(i + half)] : -1;
                first.prepare(a, labels, phaseNear, rings);
                const bool needA = dirty(first, a, phaseNear);
                bool needB = false;
                if (b >= 0) {
                    second.prepare(b, labels, phaseNear, rings);
                    needB = dirty(second, b, phaseNear);
                }
                if (needA && needB) {
                    tbb::parallel_invoke([&] { first.compute(labels, current, moveA); },
                                         [&] { second.compute(labels, current, moveB); });
                    stats.expansions += 2;
                } else if (needA) {
                    first.compute(labels, current, moveA);
                    ++stats.expansions;
                } else if (needB) {
                    // Only b needs an expansion: compute it (a skipped a leaves the labels as
                    // they are, so b's move is the serial one).
                    second.compute(labels, current, moveB);
                    ++stats.expansions;
                }
                bool changedA = false;
                if (needA) {
                    expandedAt[a] = ++clock;
                    changedA = apply(moveA);
                }
                if (b >= 0) {
                    const bool stale = changedA && second.affectedBy(moveA, phaseNear);
                    if (stale) {
                        second.prepare(b, labels, phaseNear, rings);
                        needB = dirty(second, b, phaseNear);
                        if (needB) {
                            second.compute(labels, current, moveB);
                            ++stats.expansions;
                        }
                    }
                    if (needB) {
                        expandedAt[b] = ++clock;
                        apply(moveB);
                    }
                }
                const double t = std::min(1.0, (sweep + double(i + 1) / half) / std::max(1, std::min(maxSweeps, 3)));
                progress.report(from + (to - from) * t, "segmentation");
            }
            ++stats.sweeps;
            if (!improved || before - energy < options.minSweepGain * std::abs(energy)) break;
        }
    };

    const double mid = begin + 0.5 * (end - begin);
    std::vector<int> order;
    if (step > 1 && L > step) {
        for (int l = 0; l < L; l += step) order.push_back(l);
        phase(order, -1, 0, options.coarseSweeps, begin, mid);
    }
    order.resize(static_cast<std::size_t>(L));
    std::iota(order.begin(), order.end(), 0);
    phase(order, near, options.bandRings, options.maxSweeps, mid, end);
    return stats;
}

} // namespace fresa::cam::detail
