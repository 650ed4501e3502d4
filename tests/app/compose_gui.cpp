// SPDX-License-Identifier: GPL-3.0-or-later
// The Compose workspace (seed chapter 4): the ComposePanel with a ModelView loads rigged
// characters in the background, previews the select values of an operation (in [0, 1],
// rising with the hardness, eq. 4.2), queues remove / detach, cancels and runs the queue
// off the UI thread, shows the result's weights and poses it by linear blend skinning,
// saves it as glTF, and sends its fabrication mesh to Plan. Uses the assimp test models
// (Debian assimp-testmodels; skipped when absent). With QT_QPA_PLATFORM=xcb under xvfb-run
// it also writes screenshots (/tmp/compose-preview.png, /tmp/compose-result.png) and picks
// a joint in the view; under the offscreen platform those parts are skipped.
// The replace test loads Testwuson twice, replaces A's left hind leg (HindLeg_L_02) by B's
// left foreleg (ForeLeg_L_02), places the part with the gizmo (scripted and, on a display,
// a real mouse drag), the spin boxes and undo, runs it and checks the skeleton of seed 4.2.1
// and the weights (screenshots /tmp/compose-replace-preview.png, /tmp/compose-replace-result.png).
#include "gui/compose_panel.hpp"
#include "gui/model_view.hpp"

#include "fresa/composer/character_io.hpp"
#include "fresa/composer/skeleton_merge.hpp"

#include "test_support.hpp"
#include "window_test_app.hpp"

#include <QGuiApplication>
#include <QHBoxLayout>
#include <QImage>
#include <QListWidget>
#include <QMouseEvent>
#include <QPainter>
#include <QTemporaryDir>
#include <QDoubleSpinBox>
#include <QTreeWidget>
#include <QUndoStack>

#include <Eigen/Geometry>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <set>

namespace fresa::app {
namespace {

namespace fs = std::filesystem;

const fs::path kModels = "/usr/share/assimp/models";

bool onDisplay()
{
    return std::getenv("DISPLAY") != nullptr && QGuiApplication::platformName() == QStringLiteral("xcb");
}

struct Events {
    int loaded = 0, loadFailures = 0, previews = 0, queueFailures = 0, composed = 0, failures = 0, cancels = 0,
        sent = 0;
    QString lastFailure;
    std::shared_ptr<const core::Mesh> sentMesh;
    explicit Events(ComposePanel& p)
    {
        QObject::connect(&p, &ComposePanel::characterLoaded, [this](int) { ++loaded; });
        QObject::connect(&p, &ComposePanel::loadFailed, [this](const QString& m) { ++loadFailures, lastFailure = m; });
        QObject::connect(&p, &ComposePanel::previewShown, [this] { ++previews; });
        QObject::connect(&p, &ComposePanel::queueFailed, [this](const QString&) { ++queueFailures; });
        QObject::connect(&p, &ComposePanel::composed, [this] { ++composed; });
        QObject::connect(&p, &ComposePanel::composeFailed, [this](const QString& m) { ++failures, lastFailure = m; });
        QObject::connect(&p, &ComposePanel::composeCancelled, [this] { ++cancels; });
        QObject::connect(&p, &ComposePanel::sendToPlanReady,
                         [this](std::shared_ptr<const core::Mesh> m, const QString&) { ++sent, sentMesh = m; });
        QObject::connect(&p, &ComposePanel::sendFailed, [this](const QString& m) { ++failures, lastFailure = m; });
    }
};

/// The Compose workspace as the main window lays it out: the view, the panel beside it.
struct ComposeWindow {
    QWidget window;
    ModelView* view = new ModelView(&window);
    ComposePanel* panel = new ComposePanel(view, &window);
    ComposeWindow()
    {
        auto* layout = new QHBoxLayout(&window);
        layout->addWidget(view, 2);
        layout->addWidget(panel, 1);
        window.resize(1400, 900);
        view->setScene(ModelView::Scene::Compose);
        view->setDirection(ModelView::Direction::Iso);
        if (onDisplay()) window.show();
    }
};

/// The window's pixels with the 3D view's own rendering painted in (QWidget::grab does not
/// read a GL widget back).
QImage grabWindow(QWidget& window, ModelView& view)
{
    QImage image = window.grab().toImage().convertToFormat(QImage::Format_RGB32);
    const QImage scene = view.grabView().convertToFormat(QImage::Format_RGB32);
    QPainter painter(&image);
    painter.drawImage(view.mapTo(&window, QPoint(0, 0)), scene.scaled(view.size()));
    return image;
}

struct Pixels {
    std::size_t colours = 0;
    int slate = 0, clay = 0, red = 0;
};
Pixels countPixels(ModelView& view)
{
    const QImage scene = view.grabView().convertToFormat(QImage::Format_RGB32);
    std::set<QRgb> colours;
    Pixels p;
    for (int y = 0; y < scene.height(); y += 2)
        for (int x = 0; x < scene.width(); x += 2) {
            const QRgb c = scene.pixel(x, y);
            colours.insert(c);
            if (qBlue(c) > qRed(c) + 40 && qBlue(c) > qGreen(c) + 10) ++p.slate;
            if (qRed(c) > qBlue(c) + 25 && qGreen(c) > qBlue(c) + 10) ++p.clay;
            if (qRed(c) > qGreen(c) + 70 && qRed(c) > qBlue(c) + 70) ++p.red;
        }
    p.colours = colours.size();
    return p;
}

int jointIndex(const composer::Character& c, const std::string& name)
{
    const int j = composer::findJoint(c, name);
    EXPECT_GE(j, 0) << name;
    return j;
}

TEST(ComposeWorkspace, LoadsPreviewsQueuesRunsPosesSavesAndSends)
{
    if (!fs::exists(kModels / "X" / "Testwuson.X")) GTEST_SKIP() << "no assimp test models in " << kModels;
    test::windowTestApp();
    ComposeWindow w;
    QWidget& window = w.window;
    ModelView* view = w.view;
    ComposePanel* panel = w.panel;
    Events events(*panel);

    // A small glTF: two joints, the root and a leaf, so no operation is possible on it.
    panel->loadCharacter(QString::fromStdString((kModels / "glTF2/simple_skin/simple_skin.gltf").string()));
    ASSERT_TRUE(test::waitUntil([&] { return events.loaded + events.loadFailures >= 1; }, 60000));
    ASSERT_EQ(events.loaded, 1) << events.lastFailure.toStdString();
    ASSERT_EQ(panel->characterCount(), 1);
    EXPECT_EQ(panel->character(0)->joints.size(), 2u);
    EXPECT_EQ(panel->jointTree()->topLevelItemCount(), 1);
    ASSERT_TRUE(panel->selectJoint(0));
    EXPECT_FALSE(panel->queueOperation());  // a root
    EXPECT_EQ(events.queueFailures, 1);
    // A missing file fails with a message and leaves the list as it was.
    panel->loadCharacter(QStringLiteral("/nonexistent/character.glb"));
    ASSERT_TRUE(test::waitUntil([&] { return events.loadFailures >= 1; }, 30000));
    EXPECT_EQ(panel->characterCount(), 1);

    panel->loadCharacter(QString::fromStdString((kModels / "X/Testwuson.X").string()));
    ASSERT_TRUE(test::waitUntil([&] { return events.loaded >= 2; }, 60000)) << events.lastFailure.toStdString();
    ASSERT_EQ(panel->characterCount(), 2);
    ASSERT_EQ(panel->shownCharacter(), 1);
    EXPECT_EQ(view->composeFigureCount(), 2);  // both drawn, side by side
    const auto wuson = panel->character(1);
    const std::size_t vertices = wuson->mesh.vertexCount();
    // The tree holds every joint once.
    int items = 0;
    for (QTreeWidgetItemIterator it(panel->jointTree()); *it; ++it) ++items;
    EXPECT_EQ(items, static_cast<int>(wuson->joints.size()));

    // Preview of removing the tail at Tail03 (selected as a click in the tree does).
    const int tail = jointIndex(*wuson, "Tail03");
    panel->setOperation(composer::Operation::Remove);
    panel->setHardness(-0.6);
    const int before = events.previews;
    ASSERT_TRUE(panel->selectJoint(tail));
    ASSERT_TRUE(test::waitUntil([&] {
        return events.previews > before && panel->preview() && std::abs(panel->preview()->hardness + 0.6) < 1e-12;
    }, 30000));
    ASSERT_EQ(panel->preview()->selections.size(), 1u);
    const std::vector<double> soft = panel->preview()->selections[0].select;
    ASSERT_EQ(soft.size(), vertices);
    int kept = 0, dropped = 0;
    for (const double s : soft) {
        ASSERT_GE(s, 0.0);
        ASSERT_LE(s, 1.0);
        kept += s > 0.99;
        dropped += s < 0.01;
    }
    EXPECT_GT(kept, 1000);   // the body
    EXPECT_GT(dropped, 100); // the tail from Tail03 on
    if (onDisplay()) {
        QCoreApplication::processEvents();
        const Pixels p = countPixels(*view);
        EXPECT_GT(p.colours, 200u);
        EXPECT_GT(p.clay, 2000);  // kept surface
        EXPECT_GT(p.slate, 50);   // the faded tail (s near 0)
        ASSERT_TRUE(grabWindow(window, *view).save(QStringLiteral("/tmp/compose-preview.png")));
        // Picking in the view: the pixel of a joint picks a joint drawn there.
        const auto at = view->composeJointPixel(1, tail);
        ASSERT_TRUE(at.has_value());
        const auto hit = view->pickComposeJoint(at->first, at->second);
        ASSERT_TRUE(hit.has_value());
        const auto back = view->composeJointPixel(hit->first, hit->second);
        EXPECT_LE(std::hypot(back->first - at->first, back->second - at->second), 1.5);
        // A real click on the pixel of another joint, through Qt and VTK's interactor,
        // selects it in the panel (and its tree).
        const int pelvis = jointIndex(*wuson, "Pelvis");
        const auto target = view->composeJointPixel(1, pelvis);
        ASSERT_TRUE(target.has_value());
        const auto expected = view->pickComposeJoint(target->first, target->second);
        ASSERT_TRUE(expected.has_value());
        QWidget* gl = nullptr;
        for (QWidget* w : view->findChildren<QWidget*>())
            if (QByteArray(w->metaObject()->className()) == "QVTKOpenGLNativeWidget") gl = w;
        ASSERT_NE(gl, nullptr);
        const double ratio = gl->devicePixelRatioF();
        const QPointF local(target->first / ratio, gl->height() - 1 - target->second / ratio);
        QMouseEvent press(QEvent::MouseButtonPress, local, gl->mapToGlobal(local.toPoint()), Qt::LeftButton,
                          Qt::LeftButton, Qt::NoModifier);
        QCoreApplication::sendEvent(gl, &press);
        QMouseEvent release(QEvent::MouseButtonRelease, local, gl->mapToGlobal(local.toPoint()), Qt::LeftButton,
                            Qt::NoButton, Qt::NoModifier);
        QCoreApplication::sendEvent(gl, &release);
        QCoreApplication::processEvents();
        EXPECT_EQ(panel->selectedJoint(), expected->second);
        ASSERT_NE(panel->jointTree()->currentItem(), nullptr);
        EXPECT_EQ(panel->jointTree()->currentItem()->data(0, Qt::UserRole).toInt(), expected->second);
        ASSERT_TRUE(panel->selectJoint(tail));
    }

    // A higher hardness keeps more (eq. 4.2: s = w^((1-o)/o) rises with h). Several slider
    // steps in a row: only the newest request's preview is shown.
    for (const double h : {-0.2, 0.1, 0.3, 0.6}) panel->setHardness(h);
    ASSERT_TRUE(test::waitUntil([&] {
        return !panel->previewing() && panel->preview() && std::abs(panel->preview()->hardness - 0.6) < 1e-12;
    }, 30000));
    const std::vector<double>& hard = panel->preview()->selections[0].select;
    ASSERT_EQ(hard.size(), vertices);
    int higher = 0;
    for (std::size_t v = 0; v < vertices; ++v) {
        ASSERT_GE(hard[v], 0.0);
        ASSERT_LE(hard[v], 1.0);
        EXPECT_GE(hard[v], soft[v] - 1e-12) << v;
        higher += hard[v] > soft[v] + 1e-6;
    }
    EXPECT_GT(higher, 10);

    // The queue: remove the tail; a detach added and taken out again.
    panel->setHardness(0.0);
    ASSERT_TRUE(panel->queueOperation());
    panel->setOperation(composer::Operation::Detach);
    ASSERT_TRUE(panel->selectJoint(jointIndex(*wuson, "Neck")));
    ASSERT_TRUE(panel->queueOperation());
    ASSERT_EQ(panel->queuedCount(), 2);
    EXPECT_EQ(panel->findChild<QListWidget*>(QStringLiteral("operationQueue"))->count(), 2);
    panel->removeQueued(1);
    ASSERT_EQ(panel->queuedCount(), 1);
    EXPECT_EQ(panel->queue()[0].operation, composer::Operation::Remove);
    EXPECT_EQ(panel->queue()[0].joint, tail);
    EXPECT_EQ(panel->queue()[0].input, 1);

    // Cancel at once: no result, the panel idle again.
    ASSERT_NE(panel->run(), nullptr);
    panel->cancel();
    EXPECT_FALSE(panel->running());
    EXPECT_EQ(events.cancels, 1);
    EXPECT_EQ(panel->result(), nullptr);

    // Run.
    ASSERT_NE(panel->run(), nullptr);
    ASSERT_TRUE(test::waitUntil([&] { return events.composed + events.failures >= 1; }, 120000));
    ASSERT_EQ(events.composed, 1) << events.lastFailure.toStdString();
    const auto result = panel->result();
    ASSERT_NE(result, nullptr);
    ASSERT_TRUE(panel->showingResult());
    const composer::Character& c = result->character;
    ASSERT_EQ(c.weights.vertexCount(), c.mesh.vertexCount());
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) ASSERT_NEAR(c.weights.sum(v), 1.0, 1e-9) << v;
    EXPECT_LT(c.joints.size(), wuson->joints.size());   // Tail03..Tail06 are gone
    EXPECT_LT(c.mesh.faceCount(), wuson->mesh.faceCount());
    EXPECT_EQ(composer::findJoint(c, "Tail04"), -1);
    EXPECT_GE(composer::findJoint(c, "Tail02"), 0);

    // Weights of a joint as the colour map, and a pose of that joint.
    const int hip = composer::findJoint(c, "HindLeg_L_01");
    ASSERT_GE(hip, 0);
    ASSERT_TRUE(panel->selectJoint(hip));
    panel->setPose(50.0);
    const auto& posed = panel->posedPositions();
    ASSERT_EQ(posed.size(), c.mesh.vertexCount());
    std::size_t moved = 0, unweightedMoved = 0;
    for (std::size_t v = 0; v < posed.size(); ++v) {
        ASSERT_TRUE(posed[v].allFinite()) << v;
        double subtreeWeight = 0.0;
        for (const auto& i : c.weights.influences(v)) {
            int k = static_cast<int>(i.joint);
            while (k >= 0 && k != hip) k = c.joints[static_cast<std::size_t>(k)].parent;
            if (k == hip) subtreeWeight += i.weight;
        }
        const double d = (posed[v] - c.mesh.vertices[v]).norm();
        moved += d > 1e-6;
        if (subtreeWeight == 0.0) unweightedMoved += d > 1e-9;
    }
    EXPECT_GT(moved, 50u);            // the leg turns
    EXPECT_EQ(unweightedMoved, 0u);   // nothing the leg's joints do not weigh moves
    // The drawn skeleton is the skinned one: each posed joint is where linear blend skinning
    // takes its rest position bound wholly to it (M_k = G'_k IB_k, G'_k = R G_k in the leg,
    // G_k elsewhere), and every bone keeps its rest length.
    const auto& posedJoints = panel->posedJoints();
    ASSERT_EQ(posedJoints.size(), c.joints.size());
    {
        const core::Vec3 axis = jointAxis(c, hip, 2);
        const Eigen::Vector3d pivot = c.joints[std::size_t(hip)].globalRest.block<3, 1>(0, 3);
        const Eigen::Affine3d turn = Eigen::Translation3d(pivot) * Eigen::AngleAxisd(50.0 * M_PI / 180.0, axis) *
                                     Eigen::Translation3d(-pivot);
        std::size_t turned = 0;
        for (std::size_t k = 0; k < c.joints.size(); ++k) {
            int up = static_cast<int>(k);
            while (up >= 0 && up != hip) up = c.joints[static_cast<std::size_t>(up)].parent;
            const composer::Matrix4& g = c.joints[k].globalRest;
            const composer::Matrix4 posedG = up == hip ? composer::Matrix4(turn.matrix() * g) : g;
            const Eigen::Vector3d rest = g.block<3, 1>(0, 3);
            const Eigen::Vector3d skinned = (posedG * c.joints[k].inverseBind * rest.homogeneous()).head<3>();
            EXPECT_LT((posedJoints[k] - skinned).norm(), 1e-9) << c.joints[k].name;
            turned += (posedJoints[k] - rest).norm() > 1e-6;
            const int parent = c.joints[k].parent;
            if (parent < 0) continue;
            const Eigen::Vector3d restParent = c.joints[std::size_t(parent)].globalRest.block<3, 1>(0, 3);
            EXPECT_NEAR((posedJoints[k] - posedJoints[std::size_t(parent)]).norm(), (rest - restParent).norm(), 1e-9)
                << c.joints[k].name;
        }
        EXPECT_EQ(turned, 3u);  // HindLeg_L_02..04 move; the hip turns in place
    }
    if (onDisplay()) {
        QCoreApplication::processEvents();
        const Pixels p = countPixels(*view);
        EXPECT_GT(p.colours, 200u);
        EXPECT_GT(p.red, 30);  // the weight heat map near 1 on the leg
        ASSERT_TRUE(grabWindow(window, *view).save(QStringLiteral("/tmp/compose-result.png")));
    }

    // Save (glTF, as `fresa compose -o`) and read back.
    QTemporaryDir dir;
    ASSERT_TRUE(dir.isValid());
    const QString out = dir.filePath(QStringLiteral("wuson_composed.glb"));
    const composer::SaveReport saved = panel->saveResult(out);
    EXPECT_FALSE(saved.written.empty());
    const composer::Character again = composer::loadCharacter(out.toStdString());
    EXPECT_EQ(again.joints.size(), c.joints.size());
    EXPECT_EQ(again.mesh.vertexCount(), c.mesh.vertexCount());

    // Send to Plan: a coarse fabrication voxel keeps it fast; the mesh is closed.
    ASSERT_TRUE(panel->setValue("fabrication-voxel-size", "0.06"));
    ASSERT_NE(panel->sendToPlan(), nullptr);
    ASSERT_TRUE(test::waitUntil([&] { return events.sent >= 1 || events.failures > 0; }, 120000));
    ASSERT_EQ(events.sent, 1) << events.lastFailure.toStdString();
    ASSERT_NE(events.sentMesh, nullptr);
    EXPECT_GT(events.sentMesh->faceCount(), 100u);
    window.hide();
}

/// The joints in `root`'s subtree (root included).
std::size_t subtreeSize(const composer::Character& c, int root)
{
    std::size_t n = 0;
    for (std::size_t j = 0; j < c.joints.size(); ++j) {
        int k = static_cast<int>(j);
        while (k >= 0 && k != root) k = c.joints[static_cast<std::size_t>(k)].parent;
        n += k == root;
    }
    return n;
}

void expectPlacement(const composer::DonorPlacement& got, const composer::DonorPlacement& want, double tol)
{
    EXPECT_LE((got.translation - want.translation).norm(), tol) << got.translation.transpose();
    EXPECT_LE((got.rotationDegrees - want.rotationDegrees).norm(), tol) << got.rotationDegrees.transpose();
    EXPECT_NEAR(got.scale, want.scale, tol);
}

TEST(ComposeWorkspace, ReplacesAPartPlacedWithTheGizmo)
{
    if (!fs::exists(kModels / "X" / "Testwuson.X")) GTEST_SKIP() << "no assimp test models in " << kModels;
    test::windowTestApp();
    ComposeWindow w;
    QWidget& window = w.window;
    ModelView* view = w.view;
    ComposePanel* panel = w.panel;
    Events events(*panel);

    const QString wusonPath = QString::fromStdString((kModels / "X/Testwuson.X").string());
    panel->loadCharacter(wusonPath);
    ASSERT_TRUE(test::waitUntil([&] { return events.loaded + events.loadFailures >= 1; }, 60000));
    panel->loadCharacter(wusonPath);
    ASSERT_TRUE(test::waitUntil([&] { return events.loaded + events.loadFailures >= 2; }, 60000));
    ASSERT_EQ(events.loaded, 2) << events.lastFailure.toStdString();
    const auto a = panel->character(0);
    const auto b = panel->character(1);
    const int target = jointIndex(*a, "HindLeg_L_02");
    const int source = jointIndex(*b, "ForeLeg_L_02");

    // Set up the replace: the target joint on A (shown), the source joint on B, a hardness.
    ASSERT_TRUE(panel->showCharacter(0));
    panel->setOperation(composer::Operation::Replace);
    ASSERT_TRUE(panel->selectJoint(target));
    ASSERT_TRUE(panel->setDonor(1, source));
    panel->setHardness(0.2);
    ASSERT_TRUE(test::waitUntil([&] {
        return !panel->previewing() && panel->preview() && panel->preview()->selections.size() == 2 &&
               std::abs(panel->preview()->hardness - 0.2) < 1e-12;
    }, 30000));
    // The part is drawn where it goes: with no placement yet the donor joint's rest pose is
    // the receiver joint's (seed 4.1).
    ASSERT_TRUE(view->hasComposePlacement());
    const auto aligned = panel->placementTransform();
    ASSERT_TRUE(aligned.has_value());
    const composer::Matrix4& A = a->joints[std::size_t(target)].globalRest;
    const composer::Matrix4& B = b->joints[std::size_t(source)].globalRest;
    EXPECT_LT((*aligned * B - A).cwiseAbs().maxCoeff(), 1e-9);
    EXPECT_LT((view->composePlacementTransform() - *aligned).cwiseAbs().maxCoeff(), 1e-12);
    const std::vector<core::Vec3> alignedPart = view->composePlacementVertices();
    ASSERT_GT(alignedPart.size(), 50u);  // the foreleg below ForeLeg_L_02

    // The gizmo, scripted through its own handler: turn 20 degrees about Z and scale 1.2
    // through the joint, then move (0.1, 0, 0.05).
    const Eigen::Vector3d p = A.block<3, 1>(0, 3);
    const Eigen::Affine3d delta = Eigen::Translation3d(Eigen::Vector3d(0.1, 0.0, 0.05)) * Eigen::Translation3d(p) *
                                  Eigen::AngleAxisd(20.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()) *
                                  Eigen::Scaling(1.2) * Eigen::Translation3d(-p);
    const int steps = panel->undoStack()->count();
    view->dragComposePlacement(delta.matrix(), false);
    view->dragComposePlacement(Eigen::Matrix4d::Identity(), true);  // released where it is
    composer::DonorPlacement want;
    want.translation = {0.1, 0.0, 0.05};
    want.rotationDegrees = {0.0, 0.0, 20.0};
    want.scale = 1.2;
    expectPlacement(panel->placement(), want, 1e-6);
    EXPECT_EQ(panel->undoStack()->count(), steps + 1);  // one step per drag
    const auto spin = [&](const char* name) { return panel->findChild<QDoubleSpinBox*>(QString::fromLatin1(name)); };
    ASSERT_NE(spin("placementRz"), nullptr);
    EXPECT_NEAR(spin("placementRz")->value(), 20.0, 0.05);
    EXPECT_NEAR(spin("placementScale")->value(), 1.2, 5e-4);
    EXPECT_NEAR(spin("placementTx")->value(), 0.1, 5e-5);
    // The preview shows the part under composer's own donorTransform of that placement.
    const composer::Matrix4 placed = composer::donorTransform(*a, target, *b, source, panel->placement());
    EXPECT_LT((view->composePlacementTransform() - placed).cwiseAbs().maxCoeff(), 1e-9);
    const std::vector<core::Vec3> movedPart = view->composePlacementVertices();
    ASSERT_EQ(movedPart.size(), alignedPart.size());
    for (std::size_t v = 0; v < movedPart.size(); ++v)
        ASSERT_LT((movedPart[v] - (delta * alignedPart[v])).norm(), 1e-6) << v;

    // Undo and redo of the drag.
    panel->undoStack()->undo();
    expectPlacement(panel->placement(), composer::DonorPlacement{}, 1e-12);
    EXPECT_NEAR(spin("placementRz")->value(), 0.0, 1e-12);
    EXPECT_LT((view->composePlacementTransform() - *aligned).cwiseAbs().maxCoeff(), 1e-9);
    panel->undoStack()->redo();
    expectPlacement(panel->placement(), want, 1e-6);

    // A spin box edits the same placement (and the gizmo follows), one undo step.
    spin("placementTy")->setValue(-0.04);
    EXPECT_NEAR(panel->placement().translation.y(), -0.04, 1e-12);
    EXPECT_EQ(panel->undoStack()->count(), steps + 2);
    EXPECT_LT((view->composePlacementTransform() -
               composer::donorTransform(*a, target, *b, source, panel->placement()))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);

    if (onDisplay()) {
        // A real drag of the gizmo's centre handle through Qt and VTK moves the part only.
        QCoreApplication::processEvents();
        view->grabView();
        const auto at = view->composePlacementPixel();
        ASSERT_TRUE(at.has_value());
        QWidget* gl = nullptr;
        for (QWidget* w : view->findChildren<QWidget*>())
            if (QByteArray(w->metaObject()->className()) == "QVTKOpenGLNativeWidget") gl = w;
        ASSERT_NE(gl, nullptr);
        const double ratio = gl->devicePixelRatioF();
        const QPointF from(at->first / ratio, gl->height() - 1 - at->second / ratio);
        const composer::DonorPlacement before = panel->placement();
        const int stepsBefore = panel->undoStack()->count();
        const auto send = [&](QEvent::Type type, QPointF where, Qt::MouseButton button, Qt::MouseButtons buttons) {
            QMouseEvent e(type, where, gl->mapToGlobal(where.toPoint()), button, buttons, Qt::NoModifier);
            QCoreApplication::sendEvent(gl, &e);
        };
        send(QEvent::MouseButtonPress, from, Qt::LeftButton, Qt::LeftButton);
        for (int k = 1; k <= 6; ++k)
            send(QEvent::MouseMove, from + QPointF(8.0 * k, -3.0 * k), Qt::NoButton, Qt::LeftButton);
        send(QEvent::MouseButtonRelease, from + QPointF(48.0, -18.0), Qt::LeftButton, Qt::NoButton);
        QCoreApplication::processEvents();
        EXPECT_GT((panel->placement().translation - before.translation).norm(), 1e-3);
        EXPECT_LT((panel->placement().rotationDegrees - before.rotationDegrees).norm(), 1e-6);
        EXPECT_NEAR(panel->placement().scale, before.scale, 1e-9);
        EXPECT_EQ(panel->undoStack()->count(), stepsBefore + 1);
        panel->undoStack()->undo();
        expectPlacement(panel->placement(), before, 1e-12);
        view->grabView();
        ASSERT_TRUE(grabWindow(window, *view).save(QStringLiteral("/tmp/compose-replace-preview.png")));
    }

    // Queue and run: the queued replace carries the placement.
    ASSERT_TRUE(panel->queueOperation());
    ASSERT_EQ(panel->queuedCount(), 1);
    const composer::ComposeOperation op = panel->queue()[0];
    EXPECT_EQ(op.operation, composer::Operation::Replace);
    EXPECT_EQ(op.input, 0);
    EXPECT_EQ(op.joint, target);
    EXPECT_EQ(op.donorInput, 1);
    EXPECT_EQ(op.donorJoint, source);
    ASSERT_TRUE(op.hardness.has_value());
    EXPECT_NEAR(*op.hardness, 0.2, 1e-12);
    expectPlacement(op.placement, panel->placement(), 0.0);
    ASSERT_NE(panel->run(), nullptr);
    ASSERT_TRUE(test::waitUntil([&] { return events.composed + events.failures >= 1; }, 120000));
    ASSERT_EQ(events.composed, 1) << events.lastFailure.toStdString();
    const auto result = panel->result();
    ASSERT_NE(result, nullptr);
    const composer::Character& c = result->character;
    ASSERT_EQ(c.weights.vertexCount(), c.mesh.vertexCount());
    for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v) ASSERT_NEAR(c.weights.sum(v), 1.0, 1e-9) << v;
    // Seed 4.2.1: A without the target's subtree, the merged joint in its place, then the
    // donor's subtree without the donor joint (38 - 3 + 1 + 4 - 1 = 39 for these joints).
    const std::size_t expectedJoints = a->joints.size() - subtreeSize(*a, target) + 1 + subtreeSize(*b, source) - 1;
    EXPECT_EQ(c.joints.size(), expectedJoints);
    EXPECT_EQ(c.joints.size(), 39u);
    EXPECT_EQ(composer::rootJoints(c.joints).size(), 1u);
    const int merged = composer::findJoint(c, "HindLeg_L_02");
    ASSERT_GE(merged, 0);
    EXPECT_EQ(composer::findJoint(c, "HindLeg_L_03"), -1);  // the receiver's old leg is gone
    const int foreleg = composer::findJoint(c, "ForeLeg_L_03_2");  // the donor's, renamed
    ASSERT_GE(foreleg, 0);
    EXPECT_EQ(c.joints[std::size_t(foreleg)].parent, merged);
    // The donor went where the panel placed it.
    ASSERT_EQ(result->provenance.placement.size(), 2u);
    EXPECT_LT((result->provenance.placement[1] - composer::donorTransform(*a, target, *b, source, op.placement))
                  .cwiseAbs()
                  .maxCoeff(),
              1e-9);
    EXPECT_GT(result->statistics.newTriangles, 50u);
    EXPECT_FALSE(view->hasComposePlacement());  // the result has no part to place
    if (onDisplay()) {
        ASSERT_TRUE(panel->selectJoint(merged));
        QCoreApplication::processEvents();
        const Pixels px = countPixels(*view);
        EXPECT_GT(px.red, 30);  // the merged joint's weights
        ASSERT_TRUE(grabWindow(window, *view).save(QStringLiteral("/tmp/compose-replace-result.png")));
    }
    window.hide();
}

} // namespace
} // namespace fresa::app
