// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/saliency_brush.hpp"

#include "fresa/cam/saliency.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/params.hpp"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <string>
#include <system_error>

namespace fresa::app {

SaliencyBrush::SaliencyBrush(const core::Mesh& mesh, std::vector<double> computed)
    : computed_(std::move(computed))
{
    const std::size_t n = mesh.faceCount();
    if (computed_.size() != n)
        throw core::InputError("saliency brush: " + std::to_string(computed_.size()) + " saliency values for a mesh of " +
                               std::to_string(n) + " faces");
    for (std::size_t f = 0; f < n; ++f) {
        if (!(computed_[f] >= 0.0 && computed_[f] <= 1.0))
            throw core::InputError("saliency brush: the saliency of face " + std::to_string(f) + " (" +
                                   core::formatNumber(computed_[f]) + ") is outside [0, 1]");
    }
    values_ = computed_;
    painted_.assign(n, 0);

    centroids_.resize(n);
    core::BoundingBox box;
    double area = 0.0;
    for (std::size_t f = 0; f < n; ++f) {
        core::Vec3 c = core::Vec3::Zero();
        const auto idx = mesh.face(f);
        for (const core::Index v : idx) c += mesh.vertices[v];
        if (!idx.empty()) c /= static_cast<double>(idx.size());
        centroids_[f] = c;
        box.extend(c);
        area += 0.5 * mesh.faceVectorArea(f).norm();
    }
    if (n == 0) {
        cellStart_.assign(2, 0);
        return;
    }

    // About 8 centroids per occupied cell on a surface sampled evenly: cell^2 ~ 8 area / F.
    const core::Vec3 size = box.size();
    const double largest = std::max({size.x(), size.y(), size.z()});
    cell_ = std::sqrt(8.0 * area / static_cast<double>(n));
    if (!(cell_ > 0.0) || !std::isfinite(cell_)) cell_ = largest > 0.0 ? largest / 64.0 : 1.0;
    // At most 256 cells per axis and 4M cells in all (memory), at least a non-zero size.
    cell_ = std::max(cell_, largest / 256.0);
    if (!(cell_ > 0.0)) cell_ = 1.0;
    for (;;) {
        for (int a = 0; a < 3; ++a) dims_[a] = std::max(1, static_cast<int>(std::floor(size[a] / cell_)) + 1);
        if (static_cast<double>(dims_[0]) * dims_[1] * dims_[2] <= 4.0e6) break;
        cell_ *= 1.25;
    }
    origin_ = box.min;

    // Counting sort of the faces by cell: ascending face order within each cell.
    const std::size_t cells = static_cast<std::size_t>(dims_[0]) * static_cast<std::size_t>(dims_[1]) *
                              static_cast<std::size_t>(dims_[2]);
    std::vector<std::uint32_t> cellOf(n);
    cellStart_.assign(cells + 1, 0);
    for (std::size_t f = 0; f < n; ++f) {
        const core::Vec3& c = centroids_[f];
        const std::size_t k = (static_cast<std::size_t>(cellIndex(c.z(), 2)) * static_cast<std::size_t>(dims_[1]) +
                               static_cast<std::size_t>(cellIndex(c.y(), 1))) *
                                  static_cast<std::size_t>(dims_[0]) +
                              static_cast<std::size_t>(cellIndex(c.x(), 0));
        cellOf[f] = static_cast<std::uint32_t>(k);
        ++cellStart_[k + 1];
    }
    for (std::size_t k = 0; k < cells; ++k) cellStart_[k + 1] += cellStart_[k];
    cellFaces_.resize(n);
    std::vector<std::uint32_t> next(cellStart_.begin(), cellStart_.end() - 1);
    for (std::size_t f = 0; f < n; ++f) cellFaces_[next[cellOf[f]]++] = static_cast<std::uint32_t>(f);
}

int SaliencyBrush::cellIndex(double v, int axis) const
{
    const double t = std::floor((v - origin_[axis]) / cell_);
    if (!(t >= 0.0)) return 0;
    return static_cast<int>(std::min(t, static_cast<double>(dims_[axis] - 1)));
}

std::vector<std::uint32_t> SaliencyBrush::facesWithin(const core::Vec3& centre, double radius) const
{
    std::vector<std::uint32_t> out;
    if (!(radius >= 0.0) || !std::isfinite(radius) || !centre.allFinite() || centroids_.empty()) return out;
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
        // Cells the sphere's box overlaps; a box entirely outside the grid on one side
        // touches no centroid.
        const double from = (centre[a] - radius - origin_[a]) / cell_;
        const double to = (centre[a] + radius - origin_[a]) / cell_;
        if (to < 0.0 || from >= static_cast<double>(dims_[a])) return out;
        lo[a] = cellIndex(centre[a] - radius, a);
        hi[a] = cellIndex(centre[a] + radius, a);
    }
    const double r2 = radius * radius;
    for (int z = lo[2]; z <= hi[2]; ++z) {
        for (int y = lo[1]; y <= hi[1]; ++y) {
            for (int x = lo[0]; x <= hi[0]; ++x) {
                const std::size_t k =
                    (static_cast<std::size_t>(z) * static_cast<std::size_t>(dims_[1]) + static_cast<std::size_t>(y)) *
                        static_cast<std::size_t>(dims_[0]) +
                    static_cast<std::size_t>(x);
                for (std::uint32_t i = cellStart_[k]; i < cellStart_[k + 1]; ++i) {
                    const std::uint32_t f = cellFaces_[i];
                    if ((centroids_[f] - centre).squaredNorm() <= r2) out.push_back(f);
                }
            }
        }
    }
    std::sort(out.begin(), out.end());
    return out;
}

std::size_t SaliencyBrush::paint(const core::Vec3& centre, double radius)
{
    lastChanged_.clear();
    for (const std::uint32_t f : facesWithin(centre, radius)) {
        if (painted_[f] != 0) continue;
        painted_[f] = 1;
        values_[f] = 1.0;
        lastChanged_.push_back(f);
    }
    paintedCount_ += lastChanged_.size();
    return lastChanged_.size();
}

std::size_t SaliencyBrush::erase(const core::Vec3& centre, double radius)
{
    lastChanged_.clear();
    for (const std::uint32_t f : facesWithin(centre, radius)) {
        if (painted_[f] == 0) continue;
        painted_[f] = 0;
        values_[f] = computed_[f];
        lastChanged_.push_back(f);
    }
    paintedCount_ -= lastChanged_.size();
    return lastChanged_.size();
}

void SaliencyBrush::clear()
{
    lastChanged_.clear();
    for (std::size_t f = 0; f < painted_.size(); ++f) {
        if (painted_[f] == 0) continue;
        painted_[f] = 0;
        values_[f] = computed_[f];
        lastChanged_.push_back(static_cast<std::uint32_t>(f));
    }
    paintedCount_ = 0;
}

std::filesystem::path writeBrushSaliency(std::span<const double> values, const std::filesystem::path& dir)
{
    std::filesystem::path folder = dir;
    std::error_code ec;
    if (folder.empty()) {
        const std::filesystem::path tmp = std::filesystem::temp_directory_path(ec);
        if (ec) throw core::OutputError("fresa-saliency", "no temporary directory: " + ec.message());
        folder = tmp / ("fresa-saliency-" + std::to_string(::getpid()));
    }
    std::filesystem::create_directories(folder, ec);
    if (ec) throw core::OutputError(folder, "cannot create the folder: " + ec.message());
    // A new name per call (and per process: the folder may be shared with an explicit dir).
    static std::atomic<unsigned> serial{0};
    std::filesystem::path file;
    do {
        std::string name = "saliency-";
        name.append(std::to_string(::getpid())).append("-").append(std::to_string(serial.fetch_add(1) + 1));
        file = folder / (name + ".txt");
    } while (std::filesystem::exists(file, ec));
    cam::writeFaceSaliency(file, values);
    return file;
}

} // namespace fresa::app
