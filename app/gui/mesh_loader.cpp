// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/mesh_loader.hpp"

#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include <QMetaObject>

#include <chrono>
#include <exception>
#include <filesystem>
#include <new>

namespace fresa::app {

MeshLoader::MeshLoader(QObject* parent) : QObject(parent) {}

// jobs_ cancels the current load and joins every thread; the workers only post events.
MeshLoader::~MeshLoader() = default;

std::shared_ptr<QtProgress> MeshLoader::load(const QString& path)
{
    // The core reads through std::filesystem; convert once, here, on the UI thread.
    const std::filesystem::path file = path.toStdString();
    return jobs_.start([this, file, path](QtProgress& progress, std::uint64_t generation) {
        auto model = std::make_shared<LoadedModel>();
        model->path = path;
        const auto start = std::chrono::steady_clock::now();
        const JobEnd end = runGuarded(
            [&] {
                core::SubProgress reading(progress, 0.0, 0.3);
                model->mesh = core::readMesh(file, {}, &reading);
                core::SubProgress checking(progress, 0.3, 1.0);
                model->report = core::checkMesh(model->mesh, {}, &checking);
            },
            QString::fromStdString(file.string() + ": not enough memory to load this model"),
            // Not a Fresa error: still name the file so the user knows what failed.
            QString::fromStdString(file.string() + ": "));
        model->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();

        // Runs on the UI thread; dropped by Qt if the loader is gone by then.
        QMetaObject::invokeMethod(
            this,
            [this, model, end, generation] {
                if (!jobs_.finish(generation)) return; // superseded by a newer request
                if (end.cancelled) Q_EMIT cancelled(model->path);
                else if (!end.error.isEmpty()) Q_EMIT failed(model->path, end.error);
                else Q_EMIT loaded(model);
            },
            Qt::QueuedConnection);
    });
}

} // namespace fresa::app
