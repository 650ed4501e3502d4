// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/staged_folder.hpp"

#include "fresa/core/error.hpp"

#include <unistd.h>

namespace fresa::app {

namespace fs = std::filesystem;

StagedFolder::StagedFolder(const fs::path& target, const std::string& purpose)
    : target_(fs::absolute(target).lexically_normal())
{
    const fs::path parent = target_.parent_path();
    std::error_code ec;
    fs::create_directories(parent, ec);
    if (ec) throw core::OutputError(parent, "cannot create the folder: " + ec.message());
    for (int attempt = 0;; ++attempt) {
        // Built by appending: GCC 12 warns (-Wrestrict, a false positive) on "." + string.
        std::string name(1, '.');
        name.append(target_.filename().string()).append(".").append(purpose).append("-");
        name.append(std::to_string(::getpid())).append("-").append(std::to_string(attempt));
        staging_ = parent / name;
        if (fs::create_directory(staging_, ec)) break;
        if (ec || attempt > 100) throw core::OutputError(staging_, "cannot create a temporary folder: " + ec.message());
    }
}

StagedFolder::~StagedFolder()
{
    std::error_code ignored;
    if (!staging_.empty()) fs::remove_all(staging_, ignored);
}

void StagedFolder::commit(Existing existing)
{
    std::error_code ec;
    if (!fs::exists(target_)) {
        fs::rename(staging_, target_, ec);
        if (!ec) {
            staging_.clear();
            return;
        }
    }
    if (existing == Existing::Replace) {
        fs::path old = target_;
        old += ".old-" + std::to_string(::getpid());
        fs::remove_all(old, ec);
        fs::rename(target_, old, ec);
        if (ec) throw core::OutputError(target_, "cannot replace the folder: " + ec.message());
        fs::rename(staging_, target_, ec);
        if (ec) {
            std::error_code ignored;
            fs::rename(old, target_, ignored);  // the previous folder back
            throw core::OutputError(target_, "cannot move the new folder into place: " + ec.message());
        }
        staging_.clear();
        fs::remove_all(old, ec);
        return;
    }
    fs::create_directories(target_, ec);
    if (ec) throw core::OutputError(target_, "cannot create the folder: " + ec.message());
    for (const fs::directory_entry& entry : fs::directory_iterator(staging_)) {
        const fs::path to = target_ / entry.path().filename();
        if (entry.is_directory()) {
            // rename() cannot replace a non-empty folder: take the old one out of the way.
            if (fs::exists(to)) fs::remove_all(to, ec);
            if (ec) throw core::OutputError(to, "cannot replace the folder: " + ec.message());
        }
        fs::rename(entry.path(), to, ec);
        if (ec) throw core::OutputError(to, "cannot move the file into place: " + ec.message());
    }
}

} // namespace fresa::app
