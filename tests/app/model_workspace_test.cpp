// SPDX-License-Identifier: GPL-3.0-or-later
// The Model workspace's parts: the units choice of the check panel, the stock preview
// (previewStock and the cylinder in the view, following the Plan panel's parameters), and
// the rotation axis set by hand. Screenshot /tmp/model-ws.png under xvfb-run.
#include "gui/check_panel.hpp"
#include "gui/model_setup_stock.hpp"
#include "gui/model_view.hpp"
#include "gui/plan_panel.hpp"

#include "fresa/cam/plan.hpp"
#include "fresa/core/check.hpp"
#include "fresa/core/error.hpp"
#include "fresa/core/io.hpp"

#include "qt_test_app.hpp"
#include "test_shapes.hpp"
#include "test_support.hpp"

#include <QComboBox>
#include <QCoreApplication>
#include <QDoubleSpinBox>
#include <QElapsedTimer>
#include <QGuiApplication>
#include <QHBoxLayout>
#include <QLineEdit>
#include <QPainter>
#include <QToolButton>

#include <cmath>
#include <cstdlib>

namespace fresa::app {
namespace {

QApplication& app()
{
    static const bool once = [] {
        ModelView::installDefaultSurfaceFormat();
        return true;
    }();
    (void)once;
    return test::qtTestApp();
}

core::CheckReport reportOf(const core::Mesh& m) { return core::checkMesh(m); }

TEST(ModelWorkspace, UnitsChoiceEmitsTheFactorFromTheFileToMillimetres)
{
    app();
    CheckPanel panel;
    std::vector<double> spy;
    QObject::connect(&panel, &CheckPanel::unitsChosen, [&](double factor, core::Unit) { spy.push_back(factor); });
    // A 0.2-unit box: no unit in the file, the size suggests metres.
    core::Mesh small = test::boxMesh({0, 0, 0}, {0.2, 0.1, 0.1});
    panel.setReport(QStringLiteral("small.stl"), reportOf(small), 0.1);
    ASSERT_FALSE(reportOf(small).units.declared);
    EXPECT_TRUE(panel.unitsChoiceVisible());
    auto* box = panel.findChild<QComboBox*>(QStringLiteral("unitsChoice"));
    ASSERT_NE(box, nullptr);
    EXPECT_EQ(box->count(), 4);
    EXPECT_EQ(box->currentText(), QStringLiteral("mm"));  // as read, until the user picks
    // The user picks inch in the combo.
    box->setCurrentIndex(box->findText(QStringLiteral("inch")));
    ASSERT_EQ(static_cast<int>(spy.size()), 1);
    EXPECT_DOUBLE_EQ(spy[0], 25.4);
    EXPECT_EQ(panel.chosenUnit(), core::Unit::Inch);
    // Absolute factors, not relative to the last choice.
    EXPECT_TRUE(panel.chooseUnit(core::Unit::Centimetre));
    EXPECT_TRUE(panel.chooseUnit(core::Unit::Metre));
    EXPECT_TRUE(panel.chooseUnit(core::Unit::Millimetre));
    ASSERT_EQ(static_cast<int>(spy.size()), 4);
    EXPECT_DOUBLE_EQ(spy[1], 10.0);
    EXPECT_DOUBLE_EQ(spy[2], 1000.0);
    EXPECT_DOUBLE_EQ(spy[3], 1.0);
    EXPECT_FALSE(panel.chooseUnit(core::Unit::Foot));
    EXPECT_TRUE(panel.chooseUnit(core::Unit::Metre));
    ASSERT_EQ(static_cast<int>(spy.size()), 5);
    // The window re-checks the rescaled model (now declared mm): the choice stays shown.
    core::Mesh scaled = test::boxMesh({0, 0, 0}, {200, 100, 100});
    scaled.units = core::Unit::Millimetre;
    panel.setReport(QStringLiteral("small.stl"), reportOf(scaled), 0.1);
    EXPECT_TRUE(panel.unitsChoiceVisible());
    EXPECT_EQ(box->currentText(), QStringLiteral("m"));
    EXPECT_EQ(static_cast<int>(spy.size()), 5);  // showing the choice emits nothing
    // Another model with declared units: no choice, and the old one is forgotten.
    panel.setReport(QStringLiteral("part.3mf"), reportOf(scaled), 0.1);
    EXPECT_FALSE(panel.unitsChoiceVisible());
    EXPECT_EQ(panel.chosenUnit(), core::Unit::Unknown);
}

TEST(ModelWorkspace, PreviewStockScalesAndFitsAsThePlannerDoes)
{
    const core::Mesh box = test::boxMesh({10, 0, 0}, {30, 10, 5});  // 20 x 10 x 5
    StockPreview p;  // Ø60 x 100, model height 60, axis X
    const StockPreviewFit f = previewStock(box, p);
    EXPECT_DOUBLE_EQ(f.scale, 3.0);
    EXPECT_EQ(f.boxCentre, core::Vec3(20, 5, 2.5));
    EXPECT_NEAR(f.fit.lengthNeeded, 60.0, 1e-9);
    EXPECT_NEAR(f.fit.diameterNeeded, 3.0 * std::hypot(10.0, 5.0), 1e-6);
    EXPECT_TRUE(f.fit.fits);
    EXPECT_DOUBLE_EQ(f.diameter, 20.0);  // 60 mm / 3 in the model's frame
    EXPECT_DOUBLE_EQ(f.length, 100.0 / 3.0);
    EXPECT_NEAR((f.centre - f.boxCentre).norm(), 0.0, 1e-9);
    EXPECT_NE(f.label.find("60.0 x 100.0 mm"), std::string::npos) << f.label;
    // Along Z the 20 x 10 cross-section needs Ø67 > 60: does not fit.
    p.axis = core::Vec3(0, 0, 2);
    const StockPreviewFit z = previewStock(box, p);
    EXPECT_EQ(z.axis, core::Vec3::UnitZ());
    EXPECT_TRUE(z.userAxis);
    EXPECT_NEAR(z.fit.diameterNeeded, 3.0 * std::hypot(20.0, 10.0), 1e-6);
    EXPECT_FALSE(z.fit.fits);
    EXPECT_NE(z.label.find("does NOT fit"), std::string::npos);
    // The same answer as cam::fitOnAxis on the model prepared by hand.
    core::Mesh prepared = box;
    for (auto& v : prepared.vertices) v = 3.0 * (v - f.boxCentre);
    const cam::StockFit direct = cam::fitOnAxis(prepared, core::Vec3::UnitZ(), cam::Stock{60, 100});
    EXPECT_NEAR(direct.diameterNeeded, z.fit.diameterNeeded, 1e-9);
    EXPECT_NEAR((direct.centre - z.fit.centre).norm(), 0.0, 1e-9);
    p.axis = core::Vec3::Zero();
    EXPECT_THROW(previewStock(box, p), core::InputError);
    p.axis.reset();
    p.stockDiameter = 0;
    EXPECT_THROW(previewStock(box, p), core::UsageError);
}

TEST(ModelWorkspace, AxisControlSetsTheAxisParameter)
{
    app();
    PlanPanel panel;
    std::vector<ParamChange> edits;
    panel.watch([&](const std::vector<ParamChange>& c) { edits.insert(edits.end(), c.begin(), c.end()); });
    int previews = 0;
    QObject::connect(&panel, &PlanPanel::stockPreviewChanged, [&] { ++previews; });
    EXPECT_FALSE(panel.params().userAxis.has_value());
    EXPECT_EQ(panel.values(), cam::planParameterValues(cam::PlanParams{}));  // no axis: the search

    auto* y = panel.findChild<QToolButton*>(QStringLiteral("axisY"));
    ASSERT_NE(y, nullptr);
    y->click();
    EXPECT_EQ(panel.values().at("axis"), "0,1,0");
    ASSERT_TRUE(panel.params().userAxis.has_value());
    EXPECT_EQ(*panel.params().userAxis, core::Vec3::UnitY());
    EXPECT_EQ(panel.stockPreview().axis, core::Vec3::UnitY());
    ASSERT_EQ(edits.size(), 1u);
    EXPECT_EQ(edits[0].name, "axis");
    EXPECT_EQ(edits[0].before, "");
    EXPECT_EQ(edits[0].after, "0,1,0");
    EXPECT_EQ(previews, 1);

    // Typed by hand: normalised for the planner, kept as typed for the project.
    auto* edit = panel.findChild<QLineEdit*>(QStringLiteral("axis"));
    ASSERT_NE(edit, nullptr);
    edit->setText(QStringLiteral("0,3,4"));
    Q_EMIT edit->editingFinished();
    EXPECT_EQ(panel.values().at("axis"), "0,3,4");
    EXPECT_NEAR((*panel.params().userAxis - core::Vec3(0, 0.6, 0.8)).norm(), 0.0, 1e-15);
    EXPECT_FALSE(y->isChecked());
    EXPECT_EQ(edits.size(), 2u);
    // Bad text: the planner refuses it, the preview falls back to the search.
    edit->setText(QStringLiteral("1,2"));
    Q_EMIT edit->editingFinished();
    EXPECT_THROW(panel.params(), core::UsageError);
    EXPECT_FALSE(panel.stockPreview().axis.has_value());
    EXPECT_THROW(panel.setValue("axis", "0,0,0"), core::UsageError);
    // Undo / project path: quiet, then Search.
    EXPECT_TRUE(panel.setQuietly("axis", "0,0,1"));
    EXPECT_EQ(edits.size(), 3u);
    EXPECT_TRUE(panel.findChild<QToolButton*>(QStringLiteral("axisZ"))->isChecked());
    panel.findChild<QToolButton*>(QStringLiteral("axisSearch"))->click();
    EXPECT_FALSE(panel.params().userAxis.has_value());
    EXPECT_EQ(panel.values().count("axis"), 0u);
    // Reset is one gesture for every parameter, the axis included.
    panel.findChild<QToolButton*>(QStringLiteral("axisX"))->click();
    ASSERT_TRUE(panel.setValue("stock-length", "120"));
    edits.clear();
    panel.resetToDefaults();
    EXPECT_EQ(edits.size(), 2u);  // stock-length and axis
    EXPECT_EQ(panel.values(), cam::planParameterValues(cam::PlanParams{}));
}

TEST(ModelWorkspace, CylinderFollowsThePlanParameters)
{
    app();
    ModelView view;
    PlanPanel panel;
    QObject::connect(&panel, &PlanPanel::stockPreviewChanged, &view, [&] { view.setStockPreview(panel.stockPreview()); });
    const core::Mesh box = test::boxMesh({0, 0, 0}, {30, 12, 9});  // scale 2 to 60 mm
    view.setModel(box, reportOf(box));
    view.setStockPreview(panel.stockPreview());
    ASSERT_TRUE(view.stockPreviewFit().has_value());
    EXPECT_TRUE(view.stockPreviewShown());
    // The cylinder along X around the box centre: 100/2 long, 60/2 across, in the model frame.
    auto b = view.stockPreviewBounds();
    EXPECT_NEAR(b[1] - b[0], 50.0, 1e-6);
    EXPECT_NEAR(b[3] - b[2], 30.0, 0.05);
    EXPECT_NEAR(b[5] - b[4], 30.0, 0.05);
    EXPECT_NEAR(0.5 * (b[0] + b[1]), 15.0, 1e-6);
    EXPECT_NE(view.stockPreviewLabel().find("Stock \u00d860.0 x 100.0 mm"), std::string::npos) << view.stockPreviewLabel();

    // Live: a new diameter and the Z axis through the editors.
    auto* diameter = qobject_cast<QDoubleSpinBox*>(panel.editor("stock-diameter"));
    ASSERT_NE(diameter, nullptr);
    diameter->setValue(80.0);
    b = view.stockPreviewBounds();
    EXPECT_NEAR(b[3] - b[2], 40.0, 0.05);
    EXPECT_NE(view.stockPreviewLabel().find("\u00d880.0"), std::string::npos);
    panel.findChild<QToolButton*>(QStringLiteral("axisZ"))->click();
    b = view.stockPreviewBounds();
    EXPECT_NEAR(b[5] - b[4], 50.0, 1e-6);  // now the length is along Z
    EXPECT_NEAR(b[1] - b[0], 40.0, 0.05);
    ASSERT_TRUE(panel.setValue("model-height", "120"));  // scale 4: everything halves
    b = view.stockPreviewBounds();
    EXPECT_NEAR(b[5] - b[4], 25.0, 1e-6);
    EXPECT_NEAR(view.stockPreviewFit()->scale, 4.0, 1e-12);
    // Not in the Plan scene.
    view.setScene(ModelView::Scene::Plan);  // no plan: still the model, so still drawn
    EXPECT_TRUE(view.stockPreviewShown());
    view.clearStockPreview();
    EXPECT_FALSE(view.stockPreviewShown());
}

TEST(ModelWorkspace, ScreenshotWithTheStockCylinder)
{
    app();
    if (std::getenv("DISPLAY") == nullptr || QGuiApplication::platformName() != QStringLiteral("xcb"))
        GTEST_SKIP() << "needs QT_QPA_PLATFORM=xcb under xvfb-run -a";
    FRESA_REQUIRE_SHARED_MESHES(dir);
    const core::Mesh moai = core::readMesh(dir / "moai.obj");
    QWidget window;
    window.resize(1500, 860);
    auto* layout = new QHBoxLayout(&window);
    auto* check = new CheckPanel(&window);
    auto* view = new ModelView(&window);
    auto* panel = new PlanPanel(&window);
    check->setFixedWidth(330);
    panel->setFixedWidth(400);
    layout->addWidget(check);
    layout->addWidget(view, 1);
    layout->addWidget(panel);
    QObject::connect(panel, &PlanPanel::stockPreviewChanged, view, [&] { view->setStockPreview(panel->stockPreview()); });
    view->setModel(moai, reportOf(moai));
    check->setReport(QStringLiteral("moai.obj"), reportOf(moai), 0.2);
    panel->findChild<QToolButton*>(QStringLiteral("axisY"))->click();
    ASSERT_TRUE(panel->setValue("stock-diameter", "50"));
    window.show();
    QElapsedTimer t;
    t.start();
    while (t.elapsed() < 400) QCoreApplication::processEvents(QEventLoop::AllEvents, 20);
    view->setDirection(ModelView::Direction::Iso);
    ASSERT_TRUE(view->stockPreviewShown());
    QImage image = window.grab().toImage().convertToFormat(QImage::Format_RGB32);
    {
        QPainter painter(&image);
        painter.drawImage(view->mapTo(&window, QPoint(0, 0)), view->grabView().scaled(view->size()));
    }
    ASSERT_TRUE(image.save(QStringLiteral("/tmp/model-ws.png")));
}

} // namespace
} // namespace fresa::app
