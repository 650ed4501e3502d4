// Fresa — all-or-nothing folder writes for the app (job export, project results): the files
// are written into a fresh staging folder beside the target (same file system, so moving
// them is a rename), which is removed with its contents unless commit() moved it into place.
// SPDX-License-Identifier: GPL-3.0-or-later
#pragma once

#include <filesystem>
#include <string>

namespace fresa::app {

class StagedFolder {
public:
    /// How commit() treats a target folder that already exists.
    enum class Existing {
        Merge,    ///< the staged entries replace their namesakes; other files stay (job export)
        Replace,  ///< the whole old folder goes (project results)
    };
    /// Creates the parent folders of `target` and a fresh ".<name>.<purpose>-<pid>-<n>"
    /// beside it. Throws core::OutputError when either cannot be created.
    StagedFolder(const std::filesystem::path& target, const std::string& purpose);
    ~StagedFolder();
    StagedFolder(const StagedFolder&) = delete;
    StagedFolder& operator=(const StagedFolder&) = delete;

    const std::filesystem::path& path() const { return staging_; }
    const std::filesystem::path& target() const { return target_; }
    /// Moves the staged files into the target (one rename when the target is new). Throws
    /// core::OutputError; with Replace the previous folder is put back when the move fails.
    void commit(Existing existing);

private:
    std::filesystem::path target_, staging_;
};

} // namespace fresa::app
