// SPDX-License-Identifier: GPL-3.0-or-later
// The tool library editor: edits reach the saved file, a library the loader refuses is not
// written (the message names the field), tools are added with the next free number, and
// the Toolpaths panel uses the user's library once it exists.
#include "gui/job_panel.hpp"
#include "gui/tool_library_dialog.hpp"

#include "fresa/machine/tool_library.hpp"

#include "qt_test_app.hpp"
#include "test_support.hpp"

#include <QDoubleSpinBox>
#include <QLabel>
#include <QStandardPaths>
#include <QTableWidget>

#include <gtest/gtest.h>

#include <fstream>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;
namespace m = fresa::machine;

fs::path resources() { return test::sourceDir() / "resources"; }
m::ToolLibrary shipped() { return m::loadToolLibrary(resources() / "tools" / "tools.json"); }

std::string slurp(const fs::path& p)
{
    std::ifstream in(p, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), {}};
}

TEST(ToolLibraryEditor, AnEditedDiameterAndFeedReachTheSavedLibrary)
{
    test::qtTestApp();
    const test::TempDir dir;
    const fs::path target = dir / "tools.json";
    ToolLibraryDialog dialog(shipped(), target);
    ASSERT_EQ(dialog.toolCount(), static_cast<int>(shipped().tools.size()));
    ASSERT_TRUE(dialog.selectTool(0));
    auto* diameter = dialog.findChild<QDoubleSpinBox*>(QStringLiteral("toolDiameter"));
    auto* table = dialog.findChild<QTableWidget*>(QStringLiteral("cuttingTable"));
    ASSERT_NE(diameter, nullptr);
    ASSERT_NE(table, nullptr);
    diameter->setValue(2.5);
    // pvc is row 0 of knownMaterials(): a new rpm, and the computed feed follows.
    ASSERT_EQ(m::knownMaterials().front(), "pvc");
    table->item(0, 1)->setText(QStringLiteral("15000"));
    const m::Tool& t0 = dialog.library().tools.front();
    const double chip = t0.cuttingFor("pvc")->chipLoad;
    EXPECT_EQ(table->item(0, 5)->text().toLongLong(), std::lround(15000 * t0.flutes * chip));
    // Another tool selected and back: the edit is kept.
    ASSERT_TRUE(dialog.selectTool(1));
    ASSERT_TRUE(dialog.selectTool(0));
    EXPECT_EQ(diameter->value(), 2.5);
    if (const QByteArray shots = qgetenv("FRESA_SCREENSHOT_DIR"); !shots.isEmpty())
        dialog.grab().save(QString::fromUtf8(shots) + QStringLiteral("/tool-library.png"));
    ASSERT_EQ(dialog.save(), QString());
    const m::ToolLibrary saved = m::loadToolLibrary(target);
    EXPECT_EQ(saved.tools.front().diameter, 2.5);
    EXPECT_EQ(saved.tools.front().cuttingFor("pvc")->rpm, 15000);
    EXPECT_EQ(saved.tools.size(), shipped().tools.size());
}

TEST(ToolLibraryEditor, ARefusedLibraryIsNotWrittenAndTheMessageNamesTheField)
{
    test::qtTestApp();
    const test::TempDir dir;
    const fs::path target = dir / "tools.json";
    {
        ToolLibraryDialog first(shipped(), target);
        ASSERT_EQ(first.save(), QString());
    }
    const std::string before = slurp(target);
    ToolLibraryDialog dialog(shipped(), target);
    auto* table = dialog.findChild<QTableWidget*>(QStringLiteral("cuttingTable"));
    ASSERT_NE(table, nullptr);
    ASSERT_TRUE(dialog.selectTool(0));
    table->item(0, 2)->setText(QStringLiteral("9"));  // chip load far beyond diameter/2
    const QString error = dialog.save();
    EXPECT_TRUE(error.contains(QStringLiteral("chip_load"))) << error.toStdString();
    EXPECT_TRUE(error.contains(QStringLiteral("not saved"))) << error.toStdString();
    auto* shown = dialog.findChild<QLabel*>(QStringLiteral("toolLibraryError"));
    ASSERT_NE(shown, nullptr);
    EXPECT_EQ(shown->text(), error);
    EXPECT_EQ(slurp(target), before);
}

TEST(ToolLibraryEditor, AddCopiesTheSelectedToolWithTheNextNumberAndRemoveKeepsOne)
{
    test::qtTestApp();
    const test::TempDir dir;
    ToolLibraryDialog dialog(shipped(), dir / "tools.json");
    const int n = dialog.toolCount();
    int maxId = 0;
    for (const m::Tool& t : shipped().tools) maxId = std::max(maxId, t.id);
    ASSERT_TRUE(dialog.selectTool(1));
    dialog.addTool();
    ASSERT_EQ(dialog.toolCount(), n + 1);
    EXPECT_EQ(dialog.selectedTool(), n);
    const m::Tool& copy = dialog.library().tools.back();
    EXPECT_EQ(copy.id, maxId + 1);
    EXPECT_EQ(copy.diameter, shipped().tools[1].diameter);
    ASSERT_EQ(dialog.save(), QString());  // a copy with its own number is a valid library
    for (int i = 0; i < n + 5; ++i) dialog.removeTool();
    EXPECT_EQ(dialog.toolCount(), 1);
}

TEST(ToolLibraryEditor, TheToolpathsPanelUsesTheUsersLibraryOnceSaved)
{
    test::qtTestApp();
    QStandardPaths::setTestModeEnabled(true);  // ~/.qttest: never the user's real settings
    std::error_code ec;
    fs::remove(JobPanel::userToolLibrary(), ec);
    JobPanel panel(resources());
    EXPECT_EQ(panel.toolLibraryPath(), resources() / "tools" / "tools.json");
    fs::create_directories(JobPanel::userToolLibrary().parent_path());
    m::saveToolLibrary(shipped(), JobPanel::userToolLibrary());
    EXPECT_EQ(panel.toolLibraryPath(), JobPanel::userToolLibrary());
    fs::remove(JobPanel::userToolLibrary(), ec);
    QStandardPaths::setTestModeEnabled(false);
}

} // namespace
} // namespace fresa::app
