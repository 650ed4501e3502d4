// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/compose_panel.hpp"

#include "gui/model_view.hpp"
#include "gui/text_format.hpp"

#include "fresa/composer/character_io.hpp"
#include "fresa/core/error.hpp"

#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFileDialog>
#include <QFileInfo>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QLabel>
#include <QListWidget>
#include <QMessageBox>
#include <QPushButton>
#include <QScrollArea>
#include <QSlider>
#include <QTreeWidget>
#include <QUndoCommand>
#include <QUndoStack>
#include <QVBoxLayout>

#include <Eigen/Geometry>

#include <QPointer>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <numbers>
#include <set>

namespace fresa::app {
namespace {

/// Opacity of a vertex with select value s (seed Fig. 4.6: transparent near 0, opaque near
/// 1). Not quite 0 at s = 0, so the discarded part still shows where it was.
double selectOpacity(double s) { return 0.22 + 0.78 * std::clamp(s, 0.0, 1.0); }

std::vector<core::Vec3> jointPositions(const std::vector<composer::Joint>& joints)
{
    std::vector<core::Vec3> p;
    p.reserve(joints.size());
    for (const composer::Joint& j : joints) p.emplace_back(j.globalRest.block<3, 1>(0, 3));
    return p;
}

std::vector<int> jointParents(const std::vector<composer::Joint>& joints)
{
    std::vector<int> p;
    p.reserve(joints.size());
    for (const composer::Joint& j : joints) p.push_back(j.parent);
    return p;
}

bool samePlacement(const composer::DonorPlacement& a, const composer::DonorPlacement& b)
{
    return a.translation == b.translation && a.rotationDegrees == b.rotationDegrees && a.scale == b.scale;
}

bool identityPlacement(const composer::DonorPlacement& p) { return samePlacement(p, composer::DonorPlacement{}); }

} // namespace

/// One undo step of the replace placement: a drag, a Reset, a setPlacement, or a run of
/// spin-box steps (merged while they follow within ParamEditCommand's 1.5 s window).
class PlacementCommand final : public QUndoCommand {
public:
    PlacementCommand(ComposePanel* panel, composer::DonorPlacement before, composer::DonorPlacement after,
                     bool mergeable)
        : panel_(panel), before_(std::move(before)), after_(std::move(after)), mergeable_(mergeable),
          last_(std::chrono::steady_clock::now())
    {
        setText(QObject::tr("Compose: place the replaced part"));
    }
    void undo() override
    {
        if (panel_) panel_->applyPlacement(before_);
    }
    void redo() override
    {
        if (panel_) panel_->applyPlacement(after_);
    }
    int id() const override { return 0x636f6d70; }  // "comp"
    bool mergeWith(const QUndoCommand* other) override
    {
        const auto* o = dynamic_cast<const PlacementCommand*>(other);
        if (o == nullptr || !mergeable_ || !o->mergeable_ || o->panel_ != panel_ ||
            o->last_ - last_ > std::chrono::milliseconds(1500))
            return false;
        after_ = o->after_;
        last_ = o->last_;
        return true;
    }

private:
    QPointer<ComposePanel> panel_;
    composer::DonorPlacement before_, after_;
    bool mergeable_;
    std::chrono::steady_clock::time_point last_;
};

ComposePanel::ComposePanel(ModelView* view, QWidget* parent)
    : QWidget(parent), view_(view), ownUndo_(new QUndoStack(this)), undo_(ownUndo_), loadButton_(new QPushButton(tr("Load character..."), this)),
      showBox_(new QComboBox(this)), tree_(new QTreeWidget(this)), operationBox_(new QComboBox(this)),
      donorBox_(new QComboBox(this)), donorJointBox_(new QComboBox(this)),
      hardnessSlider_(new QSlider(Qt::Horizontal, this)), hardnessLabel_(new QLabel(this)),
      queueButton_(new QPushButton(tr("Add to queue"), this)), queueList_(new QListWidget(this)),
      unqueueButton_(new QPushButton(tr("Remove from queue"), this)), runButton_(new QPushButton(tr("Run"), this)),
      cancelButton_(new QPushButton(tr("Cancel"), this)), status_(new QLabel(this)), summary_(new QLabel(this)),
      poseSlider_(new QSlider(Qt::Horizontal, this)), poseLabel_(new QLabel(this)), poseAxisBox_(new QComboBox(this)),
      saveButton_(new QPushButton(tr("Save result..."), this)), sendButton_(new QPushButton(tr("Send to Plan"), this))
{
    auto* form = new QWidget;
    auto* formLayout = new QVBoxLayout(form);
    formLayout->setContentsMargins(4, 4, 4, 4);

    // Characters and the joint tree.
    auto* charactersBox = new QGroupBox(tr("Characters"), form);
    auto* charactersLayout = new QVBoxLayout(charactersBox);
    loadButton_->setObjectName(QStringLiteral("loadCharacterButton"));
    loadButton_->setToolTip(tr("Read a rigged character (glTF / GLB, FBX, X, Collada) in the background"));
    connect(loadButton_, &QPushButton::clicked, this, [this] {
        const QString path = QFileDialog::getOpenFileName(
            this, tr("Load character"), QString(),
            tr("Rigged characters (*.gltf *.glb *.fbx *.x *.X *.dae);;All files (*)"));
        if (!path.isEmpty()) loadCharacter(path);
    });
    showBox_->setObjectName(QStringLiteral("showCharacter"));
    showBox_->setToolTip(tr("The character whose skeleton the tree shows: an input, or the result"));
    connect(showBox_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this](int i) {
        if (filling_ || i < 0) return;
        const int which = showBox_->itemData(i).toInt();
        which < 0 ? showResult() : showCharacter(which);
    });
    auto* showRow = new QHBoxLayout;
    showRow->addWidget(new QLabel(tr("Show:"), charactersBox));
    showRow->addWidget(showBox_, 1);
    tree_->setObjectName(QStringLiteral("jointTree"));
    tree_->setHeaderLabels({tr("Joint"), tr("Vertices")});
    tree_->setUniformRowHeights(true);
    tree_->setMinimumHeight(200);
    tree_->header()->setStretchLastSection(false);
    tree_->header()->setSectionResizeMode(0, QHeaderView::Stretch);
    tree_->header()->setSectionResizeMode(1, QHeaderView::ResizeToContents);
    tree_->setToolTip(tr("Pick the joint of the operation (or click it in the view); greyed joints are roots or "
                         "leaves, on which no operation is possible"));
    connect(tree_, &QTreeWidget::currentItemChanged, this, [this](QTreeWidgetItem* item) {
        if (!filling_ && item) selectJoint(item->data(0, Qt::UserRole).toInt());
    });
    auto* removeButton = new QPushButton(tr("Remove"), charactersBox);
    removeButton->setObjectName(QStringLiteral("removeCharacterButton"));
    removeButton->setToolTip(tr("Remove the shown input and the queued operations that use it"));
    connect(removeButton, &QPushButton::clicked, this, [this] { removeCharacter(shown_); });
    auto* loadRow = new QHBoxLayout;
    loadRow->addWidget(loadButton_, 1);
    loadRow->addWidget(removeButton);
    charactersLayout->addLayout(loadRow);
    charactersLayout->addLayout(showRow);
    charactersLayout->addWidget(tree_, 1);
    formLayout->addWidget(charactersBox, 1);

    // The operation, its hardness and the queue.
    auto* operationGroup = new QGroupBox(tr("Operation"), form);
    auto* operationRows = new QFormLayout(operationGroup);
    operationBox_->setObjectName(QStringLiteral("operationKind"));
    operationBox_->addItem(tr("Remove (drop the joint's part)"), static_cast<int>(composer::Operation::Remove));
    operationBox_->addItem(tr("Detach (keep only the joint's part)"), static_cast<int>(composer::Operation::Detach));
    operationBox_->addItem(tr("Replace (by a donor's part)"), static_cast<int>(composer::Operation::Replace));
    connect(operationBox_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] {
        updateState();
        updatePlacementPreview();
        requestPreview();
    });
    operationRows->addRow(tr("Operation"), operationBox_);
    donorBox_->setObjectName(QStringLiteral("donorCharacter"));
    donorJointBox_->setObjectName(QStringLiteral("donorJoint"));
    donorBox_->setToolTip(tr("Replace: the character that gives the part"));
    donorJointBox_->setToolTip(tr("Replace: the donor's joint whose part replaces the selected joint's"));
    connect(donorBox_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] {
        if (filling_) return;
        fillDonorJoints();
        updatePlacementPreview();
        requestPreview();
    });
    connect(donorJointBox_, qOverload<int>(&QComboBox::currentIndexChanged), this, [this] {
        if (filling_) return;
        updatePlacementPreview();
        requestPreview();
    });
    operationRows->addRow(tr("Donor"), donorBox_);
    operationRows->addRow(tr("Donor joint"), donorJointBox_);
    // The replace placement: the spin boxes and the view's gizmo edit the same value.
    {
        const char* names[7] = {"placementTx", "placementTy", "placementTz", "placementRx",
                                "placementRy", "placementRz", "placementScale"};
        for (int k = 0; k < 7; ++k) {
            auto* box = new QDoubleSpinBox(operationGroup);
            box->setObjectName(QString::fromLatin1(names[k]));
            box->setKeyboardTracking(false);
            // Three to a row in a narrow dock: no wider than the room there is.
            box->setSizePolicy(QSizePolicy::Ignored, QSizePolicy::Fixed);
            box->setMinimumWidth(56);
            if (k < 3) {
                box->setRange(-1e6, 1e6);
                box->setDecimals(4);
                box->setSingleStep(0.01);
                box->setToolTip(tr("Move the replaced part along the receiver's %1 axis (the characters' unit; mm "
                                   "for fabrication)").arg(QChar('X' + k)));
            } else if (k < 6) {
                box->setRange(-180.0, 180.0);
                box->setDecimals(1);
                box->setSingleStep(1.0);
                box->setWrapping(true);
                box->setSuffix(QStringLiteral("\u00b0"));
                box->setToolTip(tr("Turn the replaced part about the receiver's %1 axis through the joint (degrees; "
                                   "applied X, then Y, then Z)").arg(QChar('X' + k - 3)));
            } else {
                box->setRange(0.01, 100.0);
                box->setDecimals(3);
                box->setSingleStep(0.01);
                box->setValue(1.0);
                box->setToolTip(tr("Scale the replaced part uniformly about the joint"));
            }
            connect(box, qOverload<double>(&QDoubleSpinBox::valueChanged), this, [this] {
                if (filling_) return;
                const composer::DonorPlacement after = spinPlacement();
                if (!samePlacement(after, placement_)) pushPlacement(placement_, after, true);
            });
            placeSpin_[k] = box;
        }
        placeReset_ = new QPushButton(tr("Reset"), operationGroup);
        placeReset_->setObjectName(QStringLiteral("placementReset"));
        placeReset_->setToolTip(tr("Back to the automatic alignment: the two joints' rest poses match"));
        connect(placeReset_, &QPushButton::clicked, this, &ComposePanel::resetPlacement);
        auto* moveRow = new QHBoxLayout;
        auto* turnRow = new QHBoxLayout;
        auto* scaleRow = new QHBoxLayout;
        for (int k = 0; k < 3; ++k) moveRow->addWidget(placeSpin_[k]), turnRow->addWidget(placeSpin_[k + 3]);
        scaleRow->addWidget(placeSpin_[6], 1);
        scaleRow->addWidget(placeReset_);
        operationRows->addRow(tr("Move"), moveRow);
        operationRows->addRow(tr("Turn"), turnRow);
        operationRows->addRow(tr("Scale"), scaleRow);
    }
    hardnessSlider_->setObjectName(QStringLiteral("hardnessSlider"));
    hardnessSlider_->setRange(-99, 99);  // h = value / 100, strictly inside (-1, 1)
    hardnessSlider_->setValue(0);
    hardnessSlider_->setToolTip(tr("Hardness h of eq. 4.2, in (-1, 1): above 0 keeps more of the surface, below 0 "
                                   "less; 0 uses the skinning weights as they are"));
    hardnessLabel_->setObjectName(QStringLiteral("hardnessValue"));
    hardnessLabel_->setMinimumWidth(40);
    connect(hardnessSlider_, &QSlider::valueChanged, this, [this] {
        hardnessLabel_->setText(QString::fromStdString(fixed(hardness(), 2)));
        requestPreview();
    });
    hardnessLabel_->setText(QStringLiteral("0.00"));
    auto* hardnessRow = new QHBoxLayout;
    hardnessRow->addWidget(hardnessSlider_, 1);
    hardnessRow->addWidget(hardnessLabel_);
    operationRows->addRow(tr("Hardness"), hardnessRow);
    queueButton_->setObjectName(QStringLiteral("queueOperationButton"));
    queueButton_->setToolTip(tr("Queue the operation; Run performs the whole queue together (seed 4.2.7)"));
    connect(queueButton_, &QPushButton::clicked, this, [this] { queueOperation(); });
    queueList_->setObjectName(QStringLiteral("operationQueue"));
    queueList_->setMinimumHeight(70);
    unqueueButton_->setObjectName(QStringLiteral("unqueueOperationButton"));
    connect(unqueueButton_, &QPushButton::clicked, this, [this] { removeQueued(queueList_->currentRow()); });
    connect(queueList_, &QListWidget::currentRowChanged, this, [this] { updateState(); });
    auto* queueRow = new QHBoxLayout;
    queueRow->addWidget(queueButton_);
    queueRow->addWidget(unqueueButton_);
    operationRows->addRow(queueRow);
    operationRows->addRow(queueList_);
    formLayout->addWidget(operationGroup);

    // Parameters: the selection's (its hardness is the slider's) and the fabrication mesh's.
    std::vector<core::ParamInfo> infos;
    std::map<std::string, QString> groups;
    for (const core::ParamInfo& info : composer::selectionParamTable().infos())
        if (info.name != "hardness") infos.push_back(info), groups[info.name] = tr("Select values (seed 4.2.2)");
    selectionEditors_.addGrouped(infos, groups, form, formLayout);
    selectionEditors_.resetToDefaults();
    infos.clear();
    groups.clear();
    for (const core::ParamInfo& info : composer::fabricationParamTable().infos())
        infos.push_back(info), groups[info.name] = tr("Fabrication mesh (Send to Plan)");
    fabricationEditors_.addGrouped(infos, groups, form, formLayout);
    fabricationEditors_.resetToDefaults();
    for (const auto& name : {"threshold", "rigidity", "smoothing-iterations", "rigid-components"})
        if (QWidget* w = selectionEditors_.widget(name)) {
            // Any change of the select parameters is a new preview.
            if (auto* box = qobject_cast<QAbstractSpinBox*>(w))
                connect(box, &QAbstractSpinBox::editingFinished, this, &ComposePanel::requestPreview);
        }

    // The result.
    auto* resultBox = new QGroupBox(tr("Result"), form);
    auto* resultRows = new QFormLayout(resultBox);
    summary_->setObjectName(QStringLiteral("composeSummary"));
    summary_->setWordWrap(true);
    summary_->setTextInteractionFlags(Qt::TextSelectableByMouse);
    resultRows->addRow(summary_);
    poseSlider_->setObjectName(QStringLiteral("poseSlider"));
    poseSlider_->setRange(-120, 120);
    poseSlider_->setValue(0);
    poseSlider_->setToolTip(tr("Turn the selected joint of the result (degrees, about its local axis) to see the "
                               "skinning deform the surface (linear blend skinning)"));
    connect(poseSlider_, &QSlider::valueChanged, this, [this](int degrees) { setPose(degrees); });
    poseLabel_->setObjectName(QStringLiteral("poseValue"));
    poseLabel_->setText(QStringLiteral("0\u00b0"));
    poseLabel_->setMinimumWidth(40);
    poseAxisBox_->setObjectName(QStringLiteral("poseAxis"));
    poseAxisBox_->addItems({tr("joint X"), tr("joint Y"), tr("joint Z")});
    poseAxisBox_->setCurrentIndex(2);
    connect(poseAxisBox_, qOverload<int>(&QComboBox::currentIndexChanged), this,
            [this](int axis) { setPoseAxis(axis); });
    auto* poseRow = new QHBoxLayout;
    poseRow->addWidget(poseSlider_, 1);
    poseRow->addWidget(poseLabel_);
    poseRow->addWidget(poseAxisBox_);
    resultRows->addRow(tr("Pose"), poseRow);
    saveButton_->setObjectName(QStringLiteral("saveResultButton"));
    saveButton_->setToolTip(tr("glTF 2.0 with skeleton and weights, as fresa compose -o writes it (the quad layout "
                               "goes to an OBJ beside it)"));
    connect(saveButton_, &QPushButton::clicked, this, [this] {
        const QString path = QFileDialog::getSaveFileName(this, tr("Save composed character"), QString(),
                                                          tr("glTF 2.0 (*.glb *.gltf)"));
        if (path.isEmpty()) return;
        try {
            const composer::SaveReport r = saveResult(path);
            status_->setText(tr("Saved %1 (%2 files)").arg(path).arg(r.written.size()));
        } catch (const core::Error& e) {
            status_->setText(tr("Cannot save: %1").arg(QString::fromStdString(e.what())));
        }
    });
    sendButton_->setObjectName(QStringLiteral("sendToPlanButton"));
    sendButton_->setToolTip(tr("Make the closed, manifold rest-pose surface (runs in the background) and open it "
                               "in the Plan workspace"));
    connect(sendButton_, &QPushButton::clicked, this, [this] { sendToPlan(); });
    auto* outRow = new QHBoxLayout;
    outRow->addWidget(saveButton_);
    outRow->addWidget(sendButton_);
    resultRows->addRow(outRow);
    formLayout->addWidget(resultBox);
    formLayout->addStretch(1);

    auto* scroll = new QScrollArea(this);
    scroll->setWidget(form);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);
    runButton_->setObjectName(QStringLiteral("composeButton"));
    runButton_->setDefault(true);
    runButton_->setToolTip(tr("Perform the queued operations together (composer::compose, as fresa compose)"));
    cancelButton_->setObjectName(QStringLiteral("cancelComposeButton"));
    connect(runButton_, &QPushButton::clicked, this, [this] { run(); });
    connect(cancelButton_, &QPushButton::clicked, this, &ComposePanel::cancel);
    auto* runRow = new QHBoxLayout;
    runRow->addWidget(runButton_, 1);
    runRow->addWidget(cancelButton_);
    status_->setObjectName(QStringLiteral("composeStatus"));
    status_->setWordWrap(true);
    auto* layout = new QVBoxLayout(this);
    layout->setContentsMargins(4, 4, 4, 4);
    layout->addWidget(scroll, 1);
    layout->addLayout(runRow);
    layout->addWidget(status_);

    // Workers.
    connect(&loader_, &CharacterLoadWorker::finished, this, &ComposePanel::onLoaded);
    connect(&loader_, &CharacterLoadWorker::failed, this, [this](const QString& message) {
        status_->setText(tr("Cannot load: %1").arg(message));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT loadFailed(message);
    });
    connect(&loader_, &CharacterLoadWorker::cancelled, this, [this] {
        status_->setText(tr("Loading cancelled"));
        Q_EMIT progressEnded();
        updateState();
    });
    connect(&selector_, &SelectionWorker::finished, this, &ComposePanel::onPreview);
    connect(&selector_, &SelectionWorker::failed, this,
            [this](const QString& message) { status_->setText(tr("No preview: %1").arg(message)); });
    connect(&composer_, &ComposeWorker::finished, this, &ComposePanel::onComposed);
    connect(&composer_, &ComposeWorker::failed, this, [this](const QString& message) {
        status_->setText(tr("Composing failed: %1").arg(message));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT composeFailed(message);
    });
    connect(&composer_, &ComposeWorker::cancelled, this, [this] {
        status_->setText(result_ ? tr("Cancelled; the previous result is still shown") : tr("Cancelled"));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT composeCancelled();
    });
    connect(&fabricator_, &FabricationWorker::finished, this, [this](std::shared_ptr<FabricationOutcome> o) {
        Q_EMIT progressEnded();
        updateState();
        status_->setText(tr("Fabrication mesh: %1 triangles, %2 closed components, voxel %3 (%4 s); sent to Plan")
                             .arg(o->mesh->faceCount())
                             .arg(o->report.components)
                             .arg(QString::fromStdString(core::formatNumber(o->report.voxelSize)))
                             .arg(QString::fromStdString(fixed(o->seconds, 1))));
        Q_EMIT sendToPlanReady(o->mesh, QString::fromStdString(o->source->character.name));
    });
    connect(&fabricator_, &FabricationWorker::failed, this, [this](const QString& message) {
        status_->setText(tr("No fabrication mesh: %1").arg(message));
        Q_EMIT progressEnded();
        updateState();
        Q_EMIT sendFailed(message);
    });
    connect(&fabricator_, &FabricationWorker::cancelled, this, [this] {
        status_->setText(tr("Fabrication mesh cancelled"));
        Q_EMIT progressEnded();
        updateState();
    });
    connect(view_, &ModelView::composePlacementMoved, this, [this](const Eigen::Matrix4d& transform, bool finished) {
        const auto c = character(shown_);
        const auto d = character(donorBox_->currentIndex());
        const int dj = donorJoint();
        if (showingResult() || !c || !d || !operableJoint(*c, joint_) || !operableJoint(*d, dj)) return;
        composer::DonorPlacement moved;
        try {
            moved = placementFromTransform(transform, c->joints[std::size_t(joint_)].globalRest,
                                           d->joints[std::size_t(dj)].globalRest);
        } catch (const core::UsageError& e) {
            status_->setText(tr("Placement: %1").arg(QString::fromStdString(e.what())));
            return;
        }
        if (!dragStart_) dragStart_ = placement_;
        if (!finished) {  // the part follows the gizmo already; the boxes follow quietly
            placement_ = moved;
            filling_ = true;
            for (int k = 0; k < 3; ++k) placeSpin_[k]->setValue(moved.translation[k]);
            for (int k = 0; k < 3; ++k) placeSpin_[k + 3]->setValue(moved.rotationDegrees[k]);
            placeSpin_[6]->setValue(moved.scale);
            filling_ = false;
            return;
        }
        const composer::DonorPlacement before = *dragStart_;
        dragStart_.reset();
        pushPlacement(before, moved, false);
    });
    connect(view_, &ModelView::composeJointPicked, this, [this](int figure, int joint) {
        if (!showingResult() && figure != shown_) showCharacter(figure);
        selectJoint(joint);
    });
    status_->setText(tr("Load one or more rigged characters"));
    updateState();
}

ComposePanel::~ComposePanel() = default;

std::shared_ptr<const composer::Character> ComposePanel::character(int index) const
{
    if (index < 0 || static_cast<std::size_t>(index) >= characters_.size()) return nullptr;
    return characters_[static_cast<std::size_t>(index)];
}

const composer::Character* ComposePanel::shownCharacter_() const
{
    if (showingResult()) return &result_->character;
    const auto c = character(shown_);
    return c.get();
}

std::shared_ptr<QtProgress> ComposePanel::loadCharacter(const QString& path)
{
    auto progress = loader_.run(path);
    status_->setText(tr("Loading %1...").arg(QFileInfo(path).fileName()));
    Q_EMIT progressStarted(progress, tr("Loading character"));
    updateState();
    return progress;
}

void ComposePanel::onLoaded(const std::shared_ptr<CharacterLoadOutcome>& outcome)
{
    Q_EMIT progressEnded();
    characters_.push_back(outcome->character);
    paths_.push_back(outcome->path);
    const auto& r = outcome->report;
    status_->setText(tr("Loaded %1: %2 vertices, %3 faces, %4 joints (%5)%6")
                         .arg(QString::fromStdString(outcome->character->name))
                         .arg(r.vertices)
                         .arg(r.faces)
                         .arg(r.joints)
                         .arg(QString::fromStdString(r.reader))
                         .arg(r.warnings.empty() ? QString() : tr("; %1 warnings (see the tooltip)").arg(r.warnings.size())));
    QString tip;
    for (const auto& w : r.warnings) tip += QString::fromStdString(w) + QLatin1Char('\n');
    status_->setToolTip(tip.trimmed());
    const int index = static_cast<int>(characters_.size()) - 1;
    showCharacter(index);
    Q_EMIT characterLoaded(index);
}

void ComposePanel::removeCharacter(int index)
{
    if (index < 0 || static_cast<std::size_t>(index) >= characters_.size()) return;
    characters_.erase(characters_.begin() + index);
    paths_.erase(paths_.begin() + index);
    std::vector<composer::ComposeOperation> kept;
    for (composer::ComposeOperation op : queue_) {
        if (op.input == index || op.donorInput == index) continue;
        if (op.input > index) --op.input;
        if (op.donorInput > index) --op.donorInput;
        kept.push_back(op);
    }
    queue_ = std::move(kept);
    fillQueue();
    if (!showingResult()) showCharacter(std::min(shown_, characterCount() - 1));
    else fillShowList();
}

void ComposePanel::fillShowList()
{
    filling_ = true;
    showBox_->clear();
    for (std::size_t i = 0; i < characters_.size(); ++i)
        showBox_->addItem(QString::fromStdString(characters_[i]->name), static_cast<int>(i));
    if (result_) showBox_->addItem(tr("Result: %1").arg(QString::fromStdString(result_->character.name)), -1);
    showBox_->setCurrentIndex(showingResult() ? showBox_->count() - 1 : shown_);
    // The donor list: every input.
    const int donor = donorBox_->currentIndex();
    donorBox_->clear();
    for (std::size_t i = 0; i < characters_.size(); ++i)
        donorBox_->addItem(QString::fromStdString(characters_[i]->name), static_cast<int>(i));
    if (donorBox_->count() > 0) donorBox_->setCurrentIndex(donor >= 0 && donor < donorBox_->count() ? donor : donorBox_->count() - 1);
    filling_ = false;
    fillDonorJoints();
}

void ComposePanel::fillDonorJoints()
{
    const bool was = filling_;
    filling_ = true;
    const QString previous = donorJointBox_->currentText();
    donorJointBox_->clear();
    if (const auto donor = character(donorBox_->currentIndex())) {
        for (std::size_t j = 0; j < donor->joints.size(); ++j)
            if (operableJoint(*donor, static_cast<int>(j)))
                donorJointBox_->addItem(QString::fromStdString(donor->joints[j].name), static_cast<int>(j));
        const int again = donorJointBox_->findText(previous);
        if (again >= 0) donorJointBox_->setCurrentIndex(again);
    }
    filling_ = was;
}

void ComposePanel::fillTree()
{
    filling_ = true;
    tree_->clear();
    const composer::Character* c = shownCharacter_();
    if (c != nullptr) {
        const auto counts = composer::influencedVertexCounts(*c);
        std::vector<QTreeWidgetItem*> items(c->joints.size(), nullptr);
        // Parents first (a joint's parent may come after it in the list: several passes).
        std::size_t placed = 0;
        for (std::size_t pass = 0; placed < c->joints.size() && pass <= c->joints.size(); ++pass)
            for (std::size_t j = 0; j < c->joints.size(); ++j) {
                if (items[j] != nullptr) continue;
                const int parent = c->joints[j].parent;
                if (parent >= 0 && items[static_cast<std::size_t>(parent)] == nullptr) continue;
                auto* item = parent < 0 ? new QTreeWidgetItem(tree_) : new QTreeWidgetItem(items[std::size_t(parent)]);
                item->setText(0, QString::fromStdString(c->joints[j].name));
                item->setText(1, QString::number(counts[j]));
                item->setData(0, Qt::UserRole, static_cast<int>(j));
                if (!showingResult() && !operableJoint(*c, static_cast<int>(j))) {
                    item->setForeground(0, palette().brush(QPalette::Disabled, QPalette::Text));
                    item->setToolTip(0, tr("a root or a leaf: no operation here"));
                }
                items[j] = item;
                ++placed;
            }
        tree_->expandAll();
        if (joint_ >= 0 && static_cast<std::size_t>(joint_) < items.size() && items[std::size_t(joint_)])
            tree_->setCurrentItem(items[static_cast<std::size_t>(joint_)]);
    }
    filling_ = false;
}

bool ComposePanel::showCharacter(int index)
{
    if (index < 0 || index >= characterCount()) {
        if (characters_.empty() && !result_) {
            shown_ = -1;
            joint_ = -1;
            fillShowList();
            fillTree();
            redraw(true);
        }
        return false;
    }
    const bool wasResult = showingResult();
    if (index != shown_ || wasResult) joint_ = -1;
    shown_ = index;
    // Placement steps of 1% of the character's size.
    const double size = characters_[static_cast<std::size_t>(index)]->mesh.bounds().size().maxCoeff();
    if (std::isfinite(size) && size > 0)
        for (int k = 0; k < 3; ++k) placeSpin_[k]->setSingleStep(0.01 * size);
    preview_.reset();
    selector_.invalidate();
    fillShowList();
    fillTree();
    redraw(true);
    updateState();
    requestPreview();
    return true;
}

bool ComposePanel::showResult()
{
    if (!result_) return false;
    shown_ = -1;
    joint_ = -1;
    preview_.reset();
    selector_.invalidate();
    posed_.clear();
    posedJoints_ = jointPositions(result_->character.joints);
    filling_ = true;
    poseSlider_->setValue(0);
    poseLabel_->setText(QStringLiteral("0\u00b0"));
    filling_ = false;
    fillShowList();
    fillTree();
    redraw(true);
    updateState();
    return true;
}

bool ComposePanel::selectJoint(int joint)
{
    const composer::Character* c = shownCharacter_();
    if (c == nullptr || joint < -1 || joint >= static_cast<int>(c->joints.size())) return false;
    joint_ = joint;
    // The tree follows a pick in the view.
    filling_ = true;
    for (QTreeWidgetItemIterator it(tree_); *it; ++it)
        if ((*it)->data(0, Qt::UserRole).toInt() == joint) {
            tree_->setCurrentItem(*it);
            tree_->scrollToItem(*it);
        }
    filling_ = false;
    if (showingResult()) {
        setPose(poseDegrees());  // the posing follows the selected joint; redraws
    } else {
        preview_.reset();
        redraw(false);
        requestPreview();
    }
    updateState();
    return true;
}

void ComposePanel::setOperation(composer::Operation op)
{
    operationBox_->setCurrentIndex(operationBox_->findData(static_cast<int>(op)));
}

composer::Operation ComposePanel::operation() const
{
    return static_cast<composer::Operation>(operationBox_->currentData().toInt());
}

void ComposePanel::setHardness(double h)
{
    if (!(h > -1.0 && h < 1.0)) throw core::UsageError("hardness " + core::formatNumber(h) + " is outside (-1, 1)");
    hardnessSlider_->setValue(std::clamp(static_cast<int>(std::lround(h * 100.0)), -99, 99));
}

double ComposePanel::hardness() const { return hardnessSlider_->value() / 100.0; }

bool ComposePanel::setDonor(int character, int joint)
{
    const auto donor = this->character(character);
    if (!donor || !operableJoint(*donor, joint)) return false;
    donorBox_->setCurrentIndex(character);
    fillDonorJoints();
    const int row = donorJointBox_->findData(joint);
    if (row < 0) return false;
    donorJointBox_->setCurrentIndex(row);
    requestPreview();
    return true;
}

void ComposePanel::requestPreview()
{
    if (filling_) return;
    const auto c = character(shown_);
    if (showingResult() || !c || !operableJoint(*c, joint_)) {
        selector_.invalidate();
        return;
    }
    composer::SelectionParams params;
    try {
        selectionEditors_.forEach([&](const std::string& name, const std::string& text) {
            composer::selectionParamTable().set(params, name, text);
        });
    } catch (const core::UsageError& e) {
        status_->setText(tr("No preview: %1").arg(QString::fromStdString(e.what())));
        return;
    }
    params.hardness = hardness();
    std::vector<SelectionRequest> requests;
    const composer::Operation op = operation();
    requests.push_back({c, shown_, {op, joint_, composer::ReplaceRole::Receiver}});
    if (op == composer::Operation::Replace) {
        const int donor = donorBox_->currentIndex();
        const auto d = character(donor);
        const int donorJoint = donorJointBox_->currentData().isValid() ? donorJointBox_->currentData().toInt() : -1;
        if (d && donor != shown_ && operableJoint(*d, donorJoint))
            requests.push_back({d, donor, {op, donorJoint, composer::ReplaceRole::Donor}});
    }
    selector_.run(std::move(requests), params, ++previewRequest_);
}

void ComposePanel::onPreview(const std::shared_ptr<SelectionOutcome>& outcome)
{
    preview_ = outcome;
    redraw(false);
    Q_EMIT previewShown();
}

void ComposePanel::redraw(bool refit)
{
    std::vector<ModelView::ComposeFigure> figures;
    if (showingResult()) {
        const composer::Character& c = result_->character;
        ModelView::ComposeFigure f;
        f.mesh = c.mesh;
        if (!posed_.empty() && joint_ >= 0) f.mesh.vertices = posed_;
        f.joints = posedJoints_.size() == c.joints.size() ? posedJoints_ : jointPositions(c.joints);
        f.parents = jointParents(c.joints);
        f.label = joint_ >= 0 ? c.name + ": weights of " + c.joints[std::size_t(joint_)].name : c.name;
        if (joint_ >= 0) {
            f.scalar.assign(c.mesh.vertexCount(), 0.0);
            for (std::size_t v = 0; v < c.mesh.vertexCount(); ++v)
                for (const composer::Influence& i : c.weights.influences(v))
                    if (static_cast<int>(i.joint) == joint_) f.scalar[v] = i.weight;
        }
        figures.push_back(std::move(f));
        view_->setComposeColouring(ModelView::ComposeColouring::Weight, "weight");
    } else {
        for (std::size_t i = 0; i < characters_.size(); ++i) {
            const composer::Character& c = *characters_[i];
            ModelView::ComposeFigure f;
            f.mesh = c.mesh;
            f.joints = jointPositions(c.joints);
            f.parents = jointParents(c.joints);
            f.label = c.name;
            if (preview_)
                for (std::size_t k = 0; k < preview_->figures.size(); ++k)
                    if (preview_->figures[k] == static_cast<int>(i)) {
                        f.scalar = preview_->selections[k].select;
                        f.opacity.resize(f.scalar.size());
                        std::transform(f.scalar.begin(), f.scalar.end(), f.opacity.begin(), selectOpacity);
                    }
            figures.push_back(std::move(f));
        }
        view_->setComposeColouring(ModelView::ComposeColouring::Select, "select value");
    }
    view_->setComposeFigures(std::move(figures), refit);
    view_->setComposeHighlight(showingResult() ? 0 : shown_, joint_);
    updatePlacementPreview();
}

int ComposePanel::donorJoint() const
{
    return donorJointBox_->currentData().isValid() ? donorJointBox_->currentData().toInt() : -1;
}

std::optional<composer::Matrix4> ComposePanel::placementTransform() const
{
    const auto c = character(shown_);
    const auto d = character(donorBox_->currentIndex());
    const int dj = donorJoint();
    if (showingResult() || operation() != composer::Operation::Replace || !c || !d ||
        donorBox_->currentIndex() == shown_ || !operableJoint(*c, joint_) || !operableJoint(*d, dj))
        return std::nullopt;
    try {
        return composer::donorTransform(*c, joint_, *d, dj, placement_);
    } catch (const core::UsageError&) {
        return std::nullopt;
    }
}

void ComposePanel::updatePlacementPreview()
{
    const auto transform = placementTransform();
    if (!transform) {
        view_->clearComposePlacement();
        return;
    }
    const int donor = donorBox_->currentIndex();
    const auto d = character(donor);
    std::vector<double> select;  // the donor side's select values once previewed
    if (preview_)
        for (std::size_t k = 0; k < preview_->figures.size(); ++k)
            if (preview_->figures[k] == donor) select = preview_->selections[k].select;
    ModelView::ComposePlacementPart part;
    part.mesh = detachedPart(*d, donorJoint(), select, &part.joints, &part.parents);
    part.transform = *transform;
    view_->setComposePlacement(shown_, std::move(part));
}

composer::DonorPlacement ComposePanel::spinPlacement() const
{
    composer::DonorPlacement p;
    for (int k = 0; k < 3; ++k) p.translation[k] = placeSpin_[k]->value();
    for (int k = 0; k < 3; ++k) p.rotationDegrees[k] = placeSpin_[k + 3]->value();
    p.scale = placeSpin_[6]->value();
    return p;
}

void ComposePanel::applyPlacement(const composer::DonorPlacement& p)
{
    placement_ = p;
    dragStart_.reset();
    const bool was = filling_;
    filling_ = true;
    for (int k = 0; k < 3; ++k) placeSpin_[k]->setValue(p.translation[k]);
    for (int k = 0; k < 3; ++k) placeSpin_[k + 3]->setValue(p.rotationDegrees[k]);
    placeSpin_[6]->setValue(p.scale);
    filling_ = was;
    const auto transform = placementTransform();
    if (transform && view_->hasComposePlacement()) view_->setComposePlacementTransform(*transform);
    else updatePlacementPreview();
}

void ComposePanel::pushPlacement(const composer::DonorPlacement& before, const composer::DonorPlacement& after,
                                 bool mergeable)
{
    undo_->push(new PlacementCommand(this, before, after, mergeable));  // push runs redo: applies `after`
}

void ComposePanel::setPlacement(const composer::DonorPlacement& placement)
{
    if (!placement.translation.allFinite() || !placement.rotationDegrees.allFinite())
        throw core::UsageError("replace placement: translation and rotation must be finite");
    if (!(placement.scale > 0.0) || !std::isfinite(placement.scale))
        throw core::UsageError("replace placement: scale must be positive, got " + core::formatNumber(placement.scale));
    if (!samePlacement(placement, placement_)) pushPlacement(placement_, placement, false);
}

void ComposePanel::resetPlacement() { setPlacement(composer::DonorPlacement{}); }

void ComposePanel::setUndoStack(QUndoStack* stack) { undo_ = stack != nullptr ? stack : ownUndo_; }

bool ComposePanel::queueOperation()
{
    const auto c = character(shown_);
    auto refuse = [this](const QString& message) {
        status_->setText(message);
        Q_EMIT queueFailed(message);
        return false;
    };
    if (showingResult() || !c) return refuse(tr("Show an input character to queue an operation on it"));
    if (!operableJoint(*c, joint_))
        return refuse(joint_ < 0 ? tr("Pick a joint first")
                                 : tr("Joint %1 is a root or a leaf: no operation there")
                                       .arg(QString::fromStdString(c->joints[std::size_t(joint_)].name)));
    composer::ComposeOperation op;
    op.operation = operation();
    op.input = shown_;
    op.joint = joint_;
    op.hardness = hardness();
    if (op.operation == composer::Operation::Replace) {
        op.donorInput = donorBox_->currentIndex();
        op.donorJoint = donorJointBox_->currentData().isValid() ? donorJointBox_->currentData().toInt() : -1;
        const auto d = character(op.donorInput);
        if (!d || op.donorInput == shown_ || !operableJoint(*d, op.donorJoint))
            return refuse(tr("A replace needs a donor: another loaded character and one of its joints"));
        op.placement = placement_;
    }
    queue_.push_back(op);
    fillQueue();
    queueList_->setCurrentRow(queueList_->count() - 1);
    status_->setText(tr("%n operation(s) queued", nullptr, static_cast<int>(queue_.size())));
    updateState();
    return true;
}

void ComposePanel::removeQueued(int row)
{
    if (row < 0 || static_cast<std::size_t>(row) >= queue_.size()) return;
    queue_.erase(queue_.begin() + row);
    fillQueue();
    updateState();
}

void ComposePanel::fillQueue()
{
    std::vector<composer::Character> names;  // describeOperation wants characters; names suffice
    for (const auto& c : characters_) {
        composer::Character n;
        n.name = c->name;
        n.joints = c->joints;
        names.push_back(std::move(n));
    }
    queueList_->clear();
    for (const composer::ComposeOperation& op : queue_) {
        QString text = QString::fromStdString(composer::describeOperation(op, names));
        if (op.operation == composer::Operation::Replace && !identityPlacement(op.placement))
            text += tr(" (moved %1, %2, %3; turned %4\u00b0, %5\u00b0, %6\u00b0; scale %7)")
                        .arg(op.placement.translation.x()).arg(op.placement.translation.y())
                        .arg(op.placement.translation.z()).arg(op.placement.rotationDegrees.x())
                        .arg(op.placement.rotationDegrees.y()).arg(op.placement.rotationDegrees.z())
                        .arg(op.placement.scale);
        queueList_->addItem(text);
    }
}

composer::ComposeParams ComposePanel::composeParams() const
{
    composer::ComposeParams p;
    selectionEditors_.forEach([&](const std::string& name, const std::string& text) {
        composer::selectionParamTable().set(p.selection, name, text);
    });
    p.selection.hardness = hardness();
    return p;
}

composer::FabricationParams ComposePanel::fabricationParams() const
{
    composer::FabricationParams p;
    fabricationEditors_.forEach([&](const std::string& name, const std::string& text) {
        composer::fabricationParamTable().set(p, name, text);
    });
    return p;
}

bool ComposePanel::setValue(const std::string& name, const std::string& text)
{
    if (composer::selectionParamTable().contains(name) && name != "hardness") {
        const bool ok = selectionEditors_.set(name, text, [](const std::string& n, const std::string& t) {
            composer::SelectionParams check;
            composer::selectionParamTable().set(check, n, t);
        });
        requestPreview();
        return ok;
    }
    if (composer::fabricationParamTable().contains(name))
        return fabricationEditors_.set(name, text, [](const std::string& n, const std::string& t) {
            composer::FabricationParams check;
            composer::fabricationParamTable().set(check, n, t);
        });
    return false;
}

std::shared_ptr<QtProgress> ComposePanel::run()
{
    if (queue_.empty()) {
        const QString message = tr("Queue at least one operation first");
        status_->setText(message);
        Q_EMIT composeFailed(message);
        return nullptr;
    }
    composer::ComposeParams params;
    try {
        params = composeParams();
    } catch (const core::UsageError& e) {
        const QString message = QString::fromStdString(e.what());
        status_->setText(tr("Bad parameter: %1").arg(message));
        Q_EMIT composeFailed(message);
        return nullptr;
    }
    // Only the inputs the queue uses (compose refuses an input without an operation), in
    // the list's order.
    std::set<int> used;
    for (const auto& op : queue_) {
        used.insert(op.input);
        if (op.operation == composer::Operation::Replace) used.insert(op.donorInput);
    }
    std::map<int, int> index;
    std::vector<std::shared_ptr<const composer::Character>> inputs;
    for (const int i : used) {
        index[i] = static_cast<int>(inputs.size());
        inputs.push_back(characters_[static_cast<std::size_t>(i)]);
    }
    std::vector<composer::ComposeOperation> ops = queue_;
    for (auto& op : ops) {
        op.input = index[op.input];
        if (op.operation == composer::Operation::Replace) op.donorInput = index[op.donorInput];
    }
    auto progress = composer_.run(std::move(inputs), std::move(ops), params);
    status_->setText(tr("Composing..."));
    Q_EMIT progressStarted(progress, tr("Composing"));
    updateState();
    return progress;
}

void ComposePanel::cancel()
{
    const bool any = loader_.busy() || composer_.busy() || fabricator_.busy();
    loader_.invalidate();
    selector_.invalidate();
    const bool wasComposing = composer_.busy();
    composer_.invalidate();
    fabricator_.invalidate();
    if (any) {
        status_->setText(result_ ? tr("Cancelled; the previous result is still shown") : tr("Cancelled"));
        Q_EMIT progressEnded();
    }
    if (wasComposing) Q_EMIT composeCancelled();
    updateState();
}

void ComposePanel::onComposed(const std::shared_ptr<ComposeOutcome>& outcome)
{
    Q_EMIT progressEnded();
    result_ = outcome->result;
    const auto& st = result_->statistics;
    const auto& c = result_->character;
    std::size_t inputJoints = 0;
    for (const auto& in : outcome->inputs) inputJoints += in->joints.size();
    summary_->setText(tr("%1: %2 vertices, %3 faces (%4 kept, %5 new triangles); %6 joints (inputs: %7). "
                         "Times: fields %8 s, surface %9 s, weights %10 s, total %11 s.%12")
                          .arg(QString::fromStdString(c.name))
                          .arg(c.mesh.vertexCount())
                          .arg(c.mesh.faceCount())
                          .arg(st.keptFaces)
                          .arg(st.newTriangles)
                          .arg(c.joints.size())
                          .arg(inputJoints)
                          .arg(QString::fromStdString(fixed(st.times.fields, 2)))
                          .arg(QString::fromStdString(fixed(st.times.surface, 2)))
                          .arg(QString::fromStdString(fixed(st.times.weights, 2)))
                          .arg(QString::fromStdString(fixed(st.times.total, 2)))
                          .arg(st.warnings.empty() ? QString() : tr(" %1 warnings.").arg(st.warnings.size())));
    QString tip;
    for (const auto& w : st.warnings) tip += QString::fromStdString(w) + QLatin1Char('\n');
    summary_->setToolTip(tip.trimmed());
    status_->setText(tr("Composed in %1 s; pick a joint to see its weights, turn it with Pose")
                         .arg(QString::fromStdString(fixed(outcome->seconds, 1))));
    showResult();
    Q_EMIT composed();
}

void ComposePanel::setPose(double degrees)
{
    if (!filling_ && std::lround(degrees) != poseSlider_->value()) {
        filling_ = true;
        poseSlider_->setValue(static_cast<int>(std::lround(degrees)));
        filling_ = false;
    }
    poseLabel_->setText(QString::fromStdString(fixed(degrees, 0)) + QStringLiteral("\u00b0"));
    if (!showingResult()) return;
    const composer::Character& c = result_->character;
    if (joint_ >= 0 && degrees != 0.0) {
        const core::Vec3 axis = jointAxis(c, joint_, poseAxisBox_->currentIndex());
        posed_ = poseLinearBlend(c, joint_, axis, degrees);
        posedJoints_ = posedJointPositions(c, joint_, axis, degrees);
    } else {
        posed_.clear();
        posedJoints_ = jointPositions(c.joints);
    }
    redraw(false);
}

void ComposePanel::setPoseAxis(int axis)
{
    if (axis < 0 || axis > 2) return;
    if (poseAxisBox_->currentIndex() != axis) poseAxisBox_->setCurrentIndex(axis);  // re-enters through the signal
    else setPose(poseDegrees());
}

double ComposePanel::poseDegrees() const { return poseSlider_->value(); }

composer::SaveReport ComposePanel::saveResult(const QString& path)
{
    if (!result_) throw core::UsageError("nothing to save: run the queue first");
    return composer::saveCharacterGltf(result_->character, path.toStdString());
}

std::shared_ptr<QtProgress> ComposePanel::sendToPlan()
{
    if (!result_) return nullptr;
    composer::FabricationParams params;
    try {
        params = fabricationParams();
    } catch (const core::UsageError& e) {
        status_->setText(tr("Bad parameter: %1").arg(QString::fromStdString(e.what())));
        Q_EMIT sendFailed(QString::fromStdString(e.what()));
        return nullptr;
    }
    auto progress = fabricator_.run(result_, params);
    status_->setText(tr("Making the fabrication mesh..."));
    Q_EMIT progressStarted(progress, tr("Fabrication mesh"));
    updateState();
    return progress;
}

void ComposePanel::updateState()
{
    const bool input = !showingResult() && character(shown_) != nullptr;
    const bool replace = operation() == composer::Operation::Replace;
    operationBox_->setEnabled(input);
    hardnessSlider_->setEnabled(input);
    donorBox_->setEnabled(input && replace);
    donorJointBox_->setEnabled(input && replace);
    for (QDoubleSpinBox* box : placeSpin_) box->setEnabled(input && replace);
    placeReset_->setEnabled(input && replace);
    queueButton_->setEnabled(input && operableJoint(*character(shown_), joint_));
    unqueueButton_->setEnabled(queueList_->currentRow() >= 0);
    runButton_->setEnabled(!queue_.empty() && !composer_.busy());
    cancelButton_->setEnabled(loader_.busy() || composer_.busy() || fabricator_.busy());
    poseSlider_->setEnabled(showingResult() && joint_ >= 0);
    poseAxisBox_->setEnabled(showingResult() && joint_ >= 0);
    saveButton_->setEnabled(result_ != nullptr);
    sendButton_->setEnabled(result_ != nullptr && !fabricator_.busy());
}

} // namespace fresa::app
