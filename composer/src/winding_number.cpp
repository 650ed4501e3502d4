// Fresa — fast generalised winding number: BVH with dipole expansions (Barill et al. 2018).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "fresa/composer/winding_number.hpp"

#include "fresa/core/error.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <string>

namespace fresa::composer {

namespace {

using Vec3 = Eigen::Vector3d;
using Triangle = std::array<Vec3, 3>;

constexpr double kInvFourPi = 1.0 / (4.0 * std::numbers::pi);

Vec3 centroid(const Triangle& t) { return (t[0] + t[1] + t[2]) / 3.0; }
/// Area vector: area times unit normal.
Vec3 areaVector(const Triangle& t) { return 0.5 * (t[1] - t[0]).cross(t[2] - t[0]); }

std::vector<Triangle> collect(const core::Mesh& mesh, std::span<const core::Index> faces)
{
    std::vector<Triangle> out;
    out.reserve(faces.size() * 2);
    for (const core::Index f : faces) {
        const auto idx = mesh.face(f);
        for (std::size_t k = 1; k + 1 < idx.size(); ++k)
            out.push_back({mesh.vertices[idx[0]], mesh.vertices[idx[k]], mesh.vertices[idx[k + 1]]});
    }
    return out;
}

} // namespace

const core::ParamTable<WindingNumberParams>& windingNumberParamTable()
{
    static const core::ParamTable<WindingNumberParams> table{
        {"winding-beta", &WindingNumberParams::beta, "", 1.0, 1000.0,
         "far-field test |q - p| > beta * r of the fast winding number (Barill et al. 2018: 2)"},
        {"winding-order", &WindingNumberParams::order, "", 0, 2,
         "Taylor order of the far-field expansion (Barill et al. 2018: 0 dipoles, 1 and 2 add moments; default 2)"},
        {"winding-leaf-size", &WindingNumberParams::leafSize, "", 1, 1024, "maximum triangles per BVH leaf"}};
    return table;
}

WindingNumber::WindingNumber(const core::Mesh& mesh, const WindingNumberParams& params) : params_(params)
{
    windingNumberParamTable().validate(params, "winding number");
    mesh.validate("winding number input");
    std::vector<core::Index> all(mesh.faceCount());
    std::iota(all.begin(), all.end(), core::Index{0});
    build(collect(mesh, all));
}

WindingNumber::WindingNumber(const core::Mesh& mesh, std::span<const core::Index> faces,
                             const WindingNumberParams& params)
    : params_(params)
{
    windingNumberParamTable().validate(params, "winding number");
    mesh.validate("winding number input");
    for (std::size_t i = 0; i < faces.size(); ++i) {
        if (faces[i] >= mesh.faceCount()) {
            throw core::InputError("winding number input: face list entry " + std::to_string(i) + " is face " +
                                   std::to_string(faces[i]) + ", but the mesh has " +
                                   std::to_string(mesh.faceCount()) + " faces");
        }
    }
    build(collect(mesh, faces));
}

void WindingNumber::build(std::vector<Triangle> triangles)
{
    const std::size_t n = triangles.size();
    nodes_.clear();
    triangles_.clear();
    if (n == 0) return;

    std::vector<Vec3> centres(n);
    for (std::size_t i = 0; i < n; ++i) centres[i] = centroid(triangles[i]);
    std::vector<std::uint32_t> order(n);
    std::iota(order.begin(), order.end(), 0u);
    nodes_.reserve(2 * (n / std::max(1, params_.leafSize)) + 2);
    const std::size_t leafSize = static_cast<std::size_t>(params_.leafSize);

    // Top-down median split, depth first (left child right after its parent), with an
    // explicit stack. Ties in nth_element are broken by triangle index, so the tree depends
    // only on the input.
    struct Task {
        std::uint32_t first, count;
        std::uint32_t parent;  // node index whose `right` must be set, or UINT32_MAX
    };
    std::vector<Task> stack{{0u, static_cast<std::uint32_t>(n), UINT32_MAX}};
    while (!stack.empty()) {
        const Task task = stack.back();
        stack.pop_back();
        const auto nodeIndex = static_cast<std::uint32_t>(nodes_.size());
        if (task.parent != UINT32_MAX) nodes_[task.parent].right = nodeIndex;
        nodes_.emplace_back();
        nodes_.back().first = task.first;
        nodes_.back().count = task.count;
        if (task.count <= leafSize) continue;
        Vec3 lo = Vec3::Constant(INFINITY), hi = Vec3::Constant(-INFINITY);
        for (std::uint32_t i = task.first; i < task.first + task.count; ++i) {
            lo = lo.cwiseMin(centres[order[i]]);
            hi = hi.cwiseMax(centres[order[i]]);
        }
        int axis = 0;
        (hi - lo).maxCoeff(&axis);
        const std::uint32_t half = task.count / 2;
        auto begin = order.begin() + task.first;
        std::nth_element(begin, begin + half, begin + task.count, [&](std::uint32_t a, std::uint32_t b) {
            const double ca = centres[a][axis], cb = centres[b][axis];
            return ca < cb || (ca == cb && a < b);
        });
        // Right pushed first so that the left subtree is built (and numbered) first.
        stack.push_back({task.first + half, task.count - half, nodeIndex});
        stack.push_back({task.first, half, UINT32_MAX});
    }

    triangles_.resize(n);
    for (std::size_t i = 0; i < n; ++i) triangles_[i] = triangles[order[i]];

    // Coefficients, children before parents (reverse depth-first order).
    for (std::size_t k = nodes_.size(); k-- > 0;) {
        Node& node = nodes_[k];
        double area = 0.0;
        Vec3 weighted = Vec3::Zero(), plain = Vec3::Zero();
        for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
            const double a = areaVector(triangles_[i]).norm();
            const Vec3 c = centroid(triangles_[i]);
            area += a;
            weighted += a * c;
            plain += c;
        }
        // Degenerate (all zero-area) nodes: the plain mean; their coefficients are zero anyway.
        node.centre = area > 0.0 ? Vec3(weighted / area) : Vec3(plain / double(node.count));
        node.dipole.setZero();
        node.moment.setZero();
        for (auto& m : node.secondMoment) m.setZero();
        node.radius = 0.0;
        for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
            const Triangle& t = triangles_[i];
            const Vec3 nA = areaVector(t);
            node.dipole += nA;
            node.moment += (centroid(t) - node.centre) * nA.transpose();
            if (params_.order >= 2) {
                // Integral over the triangle of y y^T, y = x - p~: A/12 (sum of the corners'
                // y y^T + s s^T, s = sum of the corners), times the unit normal.
                const Vec3 a = t[0] - node.centre, b = t[1] - node.centre, c = t[2] - node.centre, sum = a + b + c;
                const Eigen::Matrix3d second =
                    (a * a.transpose() + b * b.transpose() + c * c.transpose() + sum * sum.transpose()) / 12.0;
                // (A * second) * (nA / A): the area cancels.
                for (int k = 0; k < 3; ++k) node.secondMoment[k] += nA[k] * second;
            }
            for (const Vec3& p : t) node.radius = std::max(node.radius, (p - node.centre).norm());
        }
    }
}

double WindingNumber::solidAngle(const Vec3& q, const Vec3& a0, const Vec3& b0, const Vec3& c0)
{
    const Vec3 a = a0 - q, b = b0 - q, c = c0 - q;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    // Van Oosterom & Strackee 1983; atan2 keeps the right branch when the denominator is
    // negative (|Omega| > pi). On the plane (numerator 0) atan2 gives 0 or +-2 pi; the
    // latter only when q is inside the triangle, where the winding number jumps anyway.
    if (numerator == 0.0) return 0.0;
    return 2.0 * std::atan2(numerator, denominator);
}

double WindingNumber::nodeExpansion(const Node& node, const Vec3& q) const
{
    // Taylor series of f(x) = (x - q) / |x - q|^3 about p~ (r = p~ - q), integrated against
    // n dA term by term (Barill et al. 2018, eq. 8 to 10):
    //   order 0: f(p).N
    //   order 1: sum_ij d_j f_i M_ji, M = integral of y n^T, y = x - p~
    //   order 2: 1/2 sum_ijk d_j d_k f_i T_jki, T_jki = integral of y_j y_k n_i
    const Vec3 r = node.centre - q;
    const double r2 = r.squaredNorm();
    const double invR = 1.0 / std::sqrt(r2);
    const double invR3 = invR * invR * invR;
    const double invR5 = invR3 / r2;
    double w = r.dot(node.dipole) * invR3;
    if (params_.order >= 1) {
        // d_j f_i = delta_ij / |r|^3 - 3 r_i r_j / |r|^5
        w += node.moment.trace() * invR3 - 3.0 * r.dot(node.moment * r) * invR5;
    }
    if (params_.order >= 2) {
        // d_k d_j f_i = -3 (delta_ij r_k + delta_ik r_j + delta_jk r_i) / |r|^5 + 15 r_i r_j r_k / |r|^7;
        // with T_i = secondMoment[i] (symmetric): the three delta terms give
        // 2 sum_i (T_i r)_i + sum_i r_i tr(T_i), the last sum_i r_i r^T T_i r.
        double deltaTerms = 0.0, cubic = 0.0;
        for (int i = 0; i < 3; ++i) {
            const Vec3 tr = node.secondMoment[i] * r;
            deltaTerms += 2.0 * tr[i] + r[i] * node.secondMoment[i].trace();
            cubic += r[i] * r.dot(tr);
        }
        w += 0.5 * (-3.0 * deltaTerms * invR5 + 15.0 * cubic * invR5 / r2);
    }
    return w * kInvFourPi;
}

double WindingNumber::windingNumber(const Vec3& q) const
{
    if (nodes_.empty()) return 0.0;
    double sum = 0.0;
    std::uint32_t stack[128];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
        const Node& node = nodes_[stack[--top]];
        const double farRadius = params_.beta * node.radius;
        if ((q - node.centre).squaredNorm() > farRadius * farRadius) {
            sum += nodeExpansion(node, q);
        } else if (node.right == 0) {
            for (std::uint32_t i = node.first; i < node.first + node.count; ++i) {
                const Triangle& t = triangles_[i];
                sum += solidAngle(q, t[0], t[1], t[2]) * kInvFourPi;
            }
        } else {
            // Median splits give depth <= log2(#T) + 1, far below the stack size.
            const auto self = static_cast<std::uint32_t>(&node - nodes_.data());
            stack[top++] = node.right;
            stack[top++] = self + 1;
        }
    }
    return sum;
}

double WindingNumber::exactWindingNumber(const Vec3& q) const
{
    double sum = 0.0;
    for (const Triangle& t : triangles_) sum += solidAngle(q, t[0], t[1], t[2]);
    return sum * kInvFourPi;
}

std::vector<double> WindingNumber::windingNumbers(std::span<const Vec3> points, core::Progress& progress) const
{
    std::vector<double> out(points.size());
    constexpr std::size_t kBlock = 1 << 14;
    progress.report(0.0, "winding numbers");
    for (std::size_t begin = 0; begin < points.size(); begin += kBlock) {
        const std::size_t end = std::min(points.size(), begin + kBlock);
        tbb::parallel_for(tbb::blocked_range<std::size_t>(begin, end, 256),
                          [&](const tbb::blocked_range<std::size_t>& range) {
                              for (std::size_t i = range.begin(); i < range.end(); ++i)
                                  out[i] = windingNumber(points[i]);
                          });
        progress.report(double(end) / double(points.size()), "winding numbers");
    }
    progress.report(1.0, "winding numbers");
    return out;
}

} // namespace fresa::composer
