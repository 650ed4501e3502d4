// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/plan_panel.hpp"

#include "gui/setup_sequence_worker.hpp"

#include "gui/plan_worker.hpp"
#include "gui/param_editors.hpp"
#include "gui/saliency_brush.hpp"
#include "gui/swatch.hpp"
#include "gui/text_format.hpp"

#include "fresa/core/error.hpp"

#include <QButtonGroup>
#include <QCheckBox>
#include <QColor>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QHBoxLayout>
#include <QHeaderView>
#include <QIcon>
#include <QLabel>
#include <QLineEdit>
#include <QListWidget>
#include <QLocale>
#include <QPainter>
#include <QPixmap>
#include <QPushButton>
#include <QRadioButton>
#include <QScrollArea>
#include <QSignalBlocker>
#include <QSpinBox>
#include <QSplitter>
#include <QToolButton>
#include <QTreeWidget>
#include <QVBoxLayout>

#include <algorithm>
#include <climits>
#include <cmath>
#include <map>

namespace fresa::app {
namespace {

QString qs(const std::string& s) { return QString::fromStdString(s); }

/// Which step declares each parameter: the titles of the panel's groups, in pipeline
/// order. Built from the steps' own tables, so a new parameter lands in its step's group.
std::map<std::string, QString> stepOfParameter()
{
    std::map<std::string, QString> step;
    const auto add = [&](const std::vector<core::ParamInfo>& infos, const QString& title) {
        for (const auto& i : infos) step.emplace(i.name, title);
    };
    add(cam::prepareParamTable().infos(), QObject::tr("Prepare (A.3.1)"));
    add(cam::saliencyParamTable().infos(), QObject::tr("Saliency (A.3.3)"));
    add(cam::axisParamTable().infos(), QObject::tr("Rotation axis (A.3.2)"));
    add(cam::visibilityParamTable().infos(), QObject::tr("Visibility (A.3.2)"));
    add(cam::segmentParamTable().infos(), QObject::tr("Segmentation (A.3.3)"));
    return step;
}



} // namespace

PlanPanel::PlanPanel(QWidget* parent)
    : QWidget(parent), infos_(cam::planParameterInfos()), planButton_(new QPushButton(tr("Plan"), this)),
      resetButton_(new QPushButton(tr("Reset to defaults"), this)),
      segmentationView_(new QRadioButton(tr("Segmentation"), this)),
      saliencyView_(new QRadioButton(tr("Saliency"), this)), summary_(new QLabel(this)),
      legend_(new QTreeWidget(this)), warnings_(new QLabel(this))
{
    // Parameters, one group per step.
    auto* form = new QWidget;
    auto* formLayout = new QVBoxLayout(form);
    formLayout->setContentsMargins(4, 4, 4, 4);
    editors_.addGrouped(infos_, stepOfParameter(), form, formLayout);
    // The inputs set by hand, first: they change what the steps below do.
    auto* byHand = new QGroupBox(tr("Rotation axis and saliency by hand"), form);
    buildAxisBox(byHand);
    formLayout->insertWidget(0, byHand);
    formLayout->addStretch(1);
    // The stock preview follows its parameters, whoever changes them (separate from watch).
    for (const char* name : {"stock-diameter", "stock-length", "model-height"}) {
        if (auto* spin = qobject_cast<QDoubleSpinBox*>(editors_.widget(name)))
            connect(spin, qOverload<double>(&QDoubleSpinBox::valueChanged), this, [this] { Q_EMIT stockPreviewChanged(); });
    }
    auto* scroll = new QScrollArea(this);
    scroll->setWidget(form);
    scroll->setWidgetResizable(true);
    scroll->setFrameShape(QFrame::NoFrame);

    // Buttons and the view switch.
    planButton_->setObjectName(QStringLiteral("planButton"));
    planButton_->setDefault(true);
    planButton_->setToolTip(tr("Plan the open model with these parameters (runs in the background)"));
    resetButton_->setObjectName(QStringLiteral("resetButton"));
    connect(planButton_, &QPushButton::clicked, this, [this] { Q_EMIT planRequested(); });
    connect(resetButton_, &QPushButton::clicked, this, &PlanPanel::resetToDefaults);
    auto* buttons = new QHBoxLayout;
    buttons->addWidget(planButton_, 1);
    buttons->addWidget(resetButton_);

    auto* viewGroup = new QButtonGroup(this);
    viewGroup->addButton(segmentationView_);
    viewGroup->addButton(saliencyView_);
    segmentationView_->setChecked(true);
    segmentationView_->setObjectName(QStringLiteral("segmentationView"));
    saliencyView_->setObjectName(QStringLiteral("saliencyView"));
    segmentationView_->setToolTip(tr("The model coloured by chart: each colour is milled from one direction"));
    saliencyView_->setToolTip(tr("The per-face saliency (A.3.3) as a heat map: red is salient, blue is flat"));
    connect(saliencyView_, &QRadioButton::toggled, this, [this](bool on) {
        // The brush paints the heat map: leaving it ends the brush.
        if (!on && brushButton_ != nullptr && brushButton_->isChecked()) brushButton_->setChecked(false);
        Q_EMIT colouringChanged(on);
    });
    auto* views = new QHBoxLayout;
    views->addWidget(new QLabel(tr("View:"), this));
    views->addWidget(segmentationView_);
    views->addWidget(saliencyView_);
    views->addStretch(1);

    // Results.
    auto* results = new QWidget(this);
    auto* resultsLayout = new QVBoxLayout(results);
    resultsLayout->setContentsMargins(0, 0, 0, 0);
    resultsLayout->addLayout(views);
    auto* brushBox = new QGroupBox(tr("Saliency brush (A.3.3)"), results);
    buildBrushBox(brushBox);
    resultsLayout->addWidget(brushBox);
    summary_->setWordWrap(true);
    summary_->setTextFormat(Qt::RichText);
    summary_->setTextInteractionFlags(Qt::TextSelectableByMouse);
    resultsLayout->addWidget(summary_);
    legend_->setObjectName(QStringLiteral("chartLegend"));
    legend_->setColumnCount(3);
    legend_->setHeaderLabels({tr("Chart"), tr("Area (mm²)"), tr("Faces")});
    legend_->setRootIsDecorated(false);
    legend_->setUniformRowHeights(true);
    legend_->header()->setStretchLastSection(false);
    legend_->header()->setSectionResizeMode(0, QHeaderView::Stretch);
    legend_->header()->setSectionResizeMode(1, QHeaderView::ResizeToContents);
    legend_->header()->setSectionResizeMode(2, QHeaderView::ResizeToContents);
    resultsLayout->addWidget(legend_, 1);
    legend_->setMinimumHeight(110);
    warnings_->setWordWrap(true);
    warnings_->setTextFormat(Qt::RichText);
    warnings_->setTextInteractionFlags(Qt::TextSelectableByMouse);
    warnings_->setAlignment(Qt::AlignTop | Qt::AlignLeft);
    // Warnings can be long sentences: give them their own scroll area under the legend.
    warningsArea_ = new QScrollArea(this);
    warningsArea_->setWidget(warnings_);
    warningsArea_->setWidgetResizable(true);
    warningsArea_->setFrameShape(QFrame::NoFrame);
    warningsArea_->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
    warningsArea_->setMaximumHeight(110);
    resultsLayout->addWidget(warningsArea_);
    // The fabrication sequence (A.3.5): exact booleans, slow on dense models, so on demand.
    auto* setupsBox = new QGroupBox(tr("Setups: stock and target (A.3.5)"), results);
    auto* setupsLayout = new QVBoxLayout(setupsBox);
    setupsButton_ = new QPushButton(tr("Compute setups"), setupsBox);
    setupsButton_->setObjectName(QStringLiteral("setupsButton"));
    setupsButton_->setToolTip(tr("Embed each chart in the stock and order the setups (seed A.3.5): per setup the "
                                 "stock it starts from and the target it must leave, by exact booleans. Takes a "
                                 "minute or more on dense models; Cancel in the status bar."));
    setupsButton_->setEnabled(false);
    connect(setupsButton_, &QPushButton::clicked, this, &PlanPanel::fabricationRequested);
    setupList_ = new QListWidget(setupsBox);
    setupList_->setObjectName(QStringLiteral("setupList"));
    setupList_->setMinimumHeight(90);
    connect(setupList_, &QListWidget::currentRowChanged, this, [this](int row) {
        if (row >= 0) Q_EMIT setupPreviewSelected(row - 1);
    });
    setupsStatus_ = new QLabel(setupsBox);
    setupsStatus_->setWordWrap(true);
    setupsLayout->addWidget(setupsButton_);
    setupsLayout->addWidget(setupList_, 1);
    setupsLayout->addWidget(setupsStatus_);
    resultsLayout->addWidget(setupsBox);

    auto* splitter = new QSplitter(Qt::Vertical, this);
    auto* top = new QWidget(splitter);
    auto* topLayout = new QVBoxLayout(top);
    topLayout->setContentsMargins(0, 0, 0, 0);
    topLayout->addWidget(scroll, 1);
    topLayout->addLayout(buttons);
    splitter->addWidget(top);
    // The results scroll when the dock is short (legend, setups and warnings stack up).
    auto* resultsScroll = new QScrollArea(splitter);
    resultsScroll->setWidget(results);
    resultsScroll->setWidgetResizable(true);
    resultsScroll->setFrameShape(QFrame::NoFrame);
    resultsScroll->setHorizontalScrollBarPolicy(Qt::ScrollBarAlwaysOff);
    splitter->addWidget(resultsScroll);
    // The result gets the larger share once there is one; the parameters scroll.
    splitter->setStretchFactor(0, 2);
    splitter->setStretchFactor(1, 3);
    splitter->setChildrenCollapsible(false);

    auto* layout = new QVBoxLayout(this);
    layout->setContentsMargins(6, 6, 6, 6);
    layout->addWidget(splitter);

    resetToDefaults();
    clearOutcome();
    setState(false, false);
}

QWidget* PlanPanel::editor(const std::string& name) const { return editors_.widget(name); }

std::map<std::string, std::string> PlanPanel::values() const
{
    auto out = editors_.values();
    if (const std::string a = axisText(); !a.empty()) out["axis"] = a;
    if (const std::string f = saliencyFileEdit_->text().toStdString(); !f.empty()) out["saliency-file"] = f;
    return out;
}

cam::PlanParams PlanPanel::params() const
{
    cam::PlanParams p;
    editors_.forEach([&](const std::string& name, const std::string& text) { cam::setPlanParameter(p, name, text); });
    p.userAxis = userAxis();
    p.saliencyFile = saliencyFileEdit_->text().toStdString();
    return p;
}

bool PlanPanel::setValue(const std::string& name, const std::string& text)
{
    if (name == "axis") {
        if (!text.empty()) parsePlanAxis(text);
        showAxis(text, true);
        return true;
    }
    if (name == "saliency-file") {
        showSaliencyFile(text, true);
        return true;
    }
    return editors_.set(name, text, [](const std::string& n, const std::string& t) {
        cam::PlanParams check;
        cam::setPlanParameter(check, n, t); // throws UsageError naming the range
    });
}

void PlanPanel::watch(ParamEdited onEdited)
{
    onEdited_ = std::move(onEdited);
    axisShown_ = axisText();
    saliencyShown_ = saliencyFileEdit_->text().toStdString();
    editors_.watch([this](const std::vector<ParamChange>& changes) { report(changes); });
}

void PlanPanel::report(const std::vector<ParamChange>& changes)
{
    if (batch_ != nullptr) batch_->insert(batch_->end(), changes.begin(), changes.end());
    else if (onEdited_) onEdited_(changes);
}

void PlanPanel::resetToDefaults()
{
    std::vector<ParamChange> changes;
    batch_ = &changes;
    editors_.resetToDefaults();
    if (axisEdit_ != nullptr) showAxis("", true);
    if (saliencyFileEdit_ != nullptr) showSaliencyFile("", true);
    batch_ = nullptr;
    if (!changes.empty() && onEdited_) onEdited_(changes);
}

bool PlanPanel::setQuietly(const std::string& name, const std::string& text)
{
    if (name == "axis") {
        if (!text.empty()) parsePlanAxis(text);
        showAxis(text, false);
        return true;
    }
    if (name == "saliency-file") {
        showSaliencyFile(text, false);
        return true;
    }
    if (editors_.widget(name) == nullptr) return false;
    cam::PlanParams check;
    cam::setPlanParameter(check, name, text);  // throws UsageError naming the range
    return editors_.setQuietly(name, text);
}

void PlanPanel::setState(bool hasModel, bool running)
{
    planButton_->setEnabled(hasModel && !running);
    planButton_->setText(running ? tr("Planning…") : tr("Plan"));
    if (!hasModel) planButton_->setToolTip(tr("Open a model first"));
    else planButton_->setToolTip(tr("Plan the open model with these parameters (runs in the background)"));
}

bool PlanPanel::saliencyView() const { return saliencyView_->isChecked(); }

void PlanPanel::showFabrication(const SetupSequenceOutcome& outcome)
{
    const QSignalBlocker block(setupList_);
    setupList_->clear();
    setupList_->addItem(tr("The model, coloured by chart"));
    const auto& setups = outcome.fabrication.setups;
    for (std::size_t k = 0; k < setups.size(); ++k) {
        const cam::FabricationSetup& st = setups[k];
        const bool side = st.name.rfind("side", 0) == 0;
        setupList_->addItem(tr("%1. %2%3: %4 → %5 cm³")
                                .arg(k + 1)
                                .arg(QString::fromStdString(st.name))
                                .arg(side ? tr(", A %1°").arg(st.aDeg, 0, 'f', 1) : QString())
                                .arg(st.stockVolume / 1000.0, 0, 'f', 1)
                                .arg(st.targetVolume / 1000.0, 0, 'f', 1));
    }
    setupList_->setCurrentRow(0);
    QString status = tr("%n setup(s) in %1 s; order cost %2 mm² (eq. A.8)", nullptr, static_cast<int>(setups.size()))
                         .arg(outcome.seconds, 0, 'f', 1)
                         .arg(outcome.fabrication.orderCost, 0, 'f', 1);
    QString warnings;
    for (const std::string& w : outcome.fabrication.warnings) warnings += QString::fromStdString(w) + QLatin1Char('\n');
    if (!warnings.isEmpty())
        status += tr("; %n warning(s) (hover)", nullptr, static_cast<int>(outcome.fabrication.warnings.size()));
    setupsStatus_->setText(status);
    setupsStatus_->setToolTip(warnings.trimmed());
    setFabricationRunning(false);
}

void PlanPanel::clearFabrication(const QString& message)
{
    {
        const QSignalBlocker block(setupList_);
        setupList_->clear();
    }
    setupsStatus_->setText(message);
    setupsStatus_->setToolTip({});
}

void PlanPanel::setFabricationRunning(bool running)
{
    setupsButton_->setEnabled(!running && segmentationView_->isEnabled());
    if (running) setupsStatus_->setText(tr("Computing the setups…"));
}

int PlanPanel::setupCount() const { return std::max(0, setupList_->count() - 1); }

bool PlanPanel::selectSetup(int index)
{
    if (index < -1 || index + 1 >= setupList_->count()) return false;
    setupList_->setCurrentRow(index + 1);
    return true;
}

void PlanPanel::clearOutcome()
{
    clearFabrication();
    setupsButton_->setEnabled(false);
    legend_->clear();
    summary_->setText(tr("<i>No plan yet: set the parameters and press Plan.</i>"));
    warnings_->clear();
    warningsArea_->hide();
    segmentationView_->setEnabled(false);
    saliencyView_->setEnabled(false);
    if (brushButton_ != nullptr) {
        brushButton_->setChecked(false);
        brushButton_->setEnabled(false);
        setBrushPainted(0, 0);
    }
}

void PlanPanel::showOutcome(const PlanOutcome& outcome)
{
    const cam::Plan& plan = outcome.plan;
    const auto& top = plan.axis.topFaces;
    const auto& bottom = plan.axis.bottomFaces;
    legend_->clear();
    for (const cam::Chart& chart : plan.segmentation.charts) {
        QString name;
        if (std::isnan(chart.angleDeg)) {
            const bool isTop = !chart.faces.empty() && std::binary_search(top.begin(), top.end(), chart.faces.front());
            const bool isBottom =
                !chart.faces.empty() && std::binary_search(bottom.begin(), bottom.end(), chart.faces.front());
            name = isTop ? tr("top") : isBottom ? tr("bottom") : tr("axial");
        } else {
            name = QStringLiteral("A = %1°").arg(qs(fixed(chart.angleDeg, 1)));
        }
        auto* item = new QTreeWidgetItem(legend_, {name, qs(fixed(chart.area, 1)), qs(count(chart.faces.size()))});
        item->setIcon(0, swatchIcon(cam::chartColor(chart.id)));
        item->setTextAlignment(1, Qt::AlignRight | Qt::AlignVCenter);
        item->setTextAlignment(2, Qt::AlignRight | Qt::AlignVCenter);
        item->setData(0, Qt::UserRole, chart.id);
    }
    const core::Vec3& a = plan.axis.axis;
    const cam::Stock stock = outcome.params.prepare.stock();
    double total = plan.sideArea + plan.topArea + plan.bottomArea;
    const double unseen = plan.segmentation.nonVisibleArea;
    const QString percent = total > 0 ? QStringLiteral(" (%1 %)").arg(qs(fixed(100.0 * unseen / total, 2))) : QString();
    summary_->setText(
        tr("<b>%1 charts</b> in %2 s<br>"
           "Axis (%3, %4, %5), stock Ø%6 × %7 mm, needs Ø%8 × %9 mm<br>"
           "Milled unseen: <b>%10 mm²</b>%11; visible from no direction: %12 mm²")
            .arg(plan.segmentation.charts.size())
            .arg(qs(fixed(outcome.seconds, 1)), qs(fixed(a.x(), 3)), qs(fixed(a.y(), 3)), qs(fixed(a.z(), 3)),
                 qs(fixed(stock.diameter, 1)), qs(fixed(stock.length, 1)), qs(fixed(plan.fit.diameterNeeded, 1)),
                 qs(fixed(plan.fit.lengthNeeded, 1)), qs(fixed(unseen, 1)))
            .arg(percent, qs(fixed(plan.neverVisibleArea, 1))));
    if (plan.warnings.empty()) {
        warningsArea_->hide();
    } else {
        QString text = QStringLiteral("<b>%1</b><ul style=\"margin-left:-20px\">").arg(tr("Warnings"));
        for (const auto& w : plan.warnings) text += QStringLiteral("<li>%1</li>").arg(qs(w).toHtmlEscaped());
        warnings_->setText(text + QStringLiteral("</ul>"));
        warningsArea_->show();
    }
    segmentationView_->setEnabled(true);
    saliencyView_->setEnabled(!outcome.segmentation.faceAttr.scalar.empty());
    brushButton_->setEnabled(!outcome.segmentation.faceAttr.scalar.empty());
    setBrushPainted(0, outcome.segmentation.faceCount());
    clearFabrication();
    setupsButton_->setEnabled(true);
}

// --- Rotation axis and saliency file by hand ---------------------------------------------

core::Vec3 PlanPanel::parsePlanAxis(const std::string& text)
{
    core::Vec3 v;
    std::size_t start = 0;
    for (int i = 0; i < 3; ++i) {
        const std::size_t comma = text.find(',', start);
        if ((i < 2) != (comma != std::string::npos))
            throw core::UsageError("axis: expected three numbers x,y,z, got '" + text + "'");
        v[i] = core::parseNumber(text.substr(start, i < 2 ? comma - start : std::string::npos), "axis");
        start = comma + 1;
    }
    if (!v.allFinite() || v.norm() == 0.0) throw core::UsageError("axis: '" + text + "' is not a direction (zero)");
    return v.normalized();
}

std::string PlanPanel::axisText() const { return axisEdit_->text().trimmed().toStdString(); }

std::optional<core::Vec3> PlanPanel::userAxis() const
{
    const std::string text = axisText();
    if (text.empty()) return std::nullopt;
    return parsePlanAxis(text);
}

StockPreview PlanPanel::stockPreview() const
{
    StockPreview p;
    const cam::PlanParams defaults;
    const auto real = [&](const char* name, double fallback) {
        auto* spin = qobject_cast<QDoubleSpinBox*>(editors_.widget(name));
        return spin != nullptr ? spin->value() : fallback;
    };
    p.stockDiameter = real("stock-diameter", defaults.prepare.stockDiameter);
    p.stockLength = real("stock-length", defaults.prepare.stockLength);
    p.modelHeight = real("model-height", defaults.prepare.modelHeight);
    try {
        p.axis = userAxis();
    } catch (const core::Error&) {
        p.axis.reset();  // a half-typed axis previews as the search
    }
    return p;
}

namespace {
constexpr const char* axisPresets[] = {"", "1,0,0", "0,1,0", "0,0,1"};
}

void PlanPanel::buildAxisBox(QGroupBox* box)
{
    auto* rows = new QFormLayout(box);
    rows->setFieldGrowthPolicy(QFormLayout::AllNonFixedFieldsGrow);
    rows->setContentsMargins(6, 4, 6, 4);
    rows->setVerticalSpacing(3);

    auto* buttonsRow = new QHBoxLayout;
    axisButtons_ = new QButtonGroup(box);
    axisButtons_->setExclusive(true);
    const char* names[] = {"axisSearch", "axisX", "axisY", "axisZ"};
    const QString labels[] = {tr("Search"), QStringLiteral("X"), QStringLiteral("Y"), QStringLiteral("Z")};
    const QString tips[] = {tr("Let the planner search the best rotation axis (A.3.2)"),
                            tr("Turn the model about its own X axis"), tr("Turn the model about its own Y axis"),
                            tr("Turn the model about its own Z axis")};
    for (int i = 0; i < 4; ++i) {
        auto* b = new QToolButton(box);
        b->setText(labels[i]);
        b->setObjectName(QString::fromLatin1(names[i]));
        b->setToolTip(tips[i]);
        b->setCheckable(true);
        b->setAutoRaise(false);
        axisButtons_->addButton(b, i);
        buttonsRow->addWidget(b);
    }
    buttonsRow->addStretch(1);
    connect(axisButtons_, &QButtonGroup::idClicked, this, [this](int id) {
        if (id >= 0 && id < 4) showAxis(axisPresets[id], true);
    });
    rows->addRow(tr("Axis"), buttonsRow);

    axisEdit_ = new QLineEdit(box);
    axisEdit_->setObjectName(QStringLiteral("axis"));
    axisEdit_->setPlaceholderText(tr("search (or x,y,z)"));
    axisEdit_->setToolTip(tr("<b>axis</b>: the rotation axis x,y,z in the model's frame, instead of the search "
                             "(A.3.2). Empty: search. Same as <tt>fresa plan --axis</tt>."));
    connect(axisEdit_, &QLineEdit::editingFinished, this, [this] { showAxis(axisText(), true); });
    rows->addRow(tr("Direction"), axisEdit_);

    auto* fileRow = new QHBoxLayout;
    saliencyFileEdit_ = new QLineEdit(box);
    saliencyFileEdit_->setObjectName(QStringLiteral("saliency-file"));
    saliencyFileEdit_->setPlaceholderText(tr("computed"));
    saliencyFileEdit_->setToolTip(tr("<b>saliency-file</b>: per-face saliency (one value in [0, 1] per line) used "
                                     "instead of the computed one; the saliency brush's Apply sets it. Same as "
                                     "<tt>fresa plan --saliency-file</tt>."));
    connect(saliencyFileEdit_, &QLineEdit::editingFinished, this,
            [this] { showSaliencyFile(saliencyFileEdit_->text().trimmed().toStdString(), true); });
    auto* clearFile = new QToolButton(box);
    clearFile->setObjectName(QStringLiteral("saliencyFileClear"));
    clearFile->setText(tr("Computed"));
    clearFile->setToolTip(tr("Forget the file: the planner computes the saliency again"));
    connect(clearFile, &QToolButton::clicked, this, [this] { showSaliencyFile("", true); });
    fileRow->addWidget(saliencyFileEdit_, 1);
    fileRow->addWidget(clearFile);
    rows->addRow(tr("Saliency file"), fileRow);
    showAxis("", false);
}

void PlanPanel::showAxis(const std::string& text, bool reportIt)
{
    const QString shown = QString::fromStdString(text);
    if (axisEdit_->text() != shown) axisEdit_->setText(shown);
    // The button of a preset; none for another direction.
    int preset = -1;
    for (int i = 0; i < 4; ++i)
        if (text == axisPresets[i]) preset = i;
    if (preset < 0 && !text.empty()) {
        try {
            const core::Vec3 a = parsePlanAxis(text);
            for (int i = 0; i < 3; ++i)
                if (a[i] == 1.0) preset = i + 1;
        } catch (const core::Error&) {
        }
    }
    if (preset >= 0) {
        axisButtons_->button(preset)->setChecked(true);
    } else {
        axisButtons_->setExclusive(false);
        for (QAbstractButton* b : axisButtons_->buttons()) b->setChecked(false);
        axisButtons_->setExclusive(true);
    }
    // A text that does not parse is marked; params() refuses it with the reason.
    QString error;
    if (!text.empty()) {
        try {
            parsePlanAxis(text);
        } catch (const core::Error& e) {
            error = QString::fromStdString(e.what());
        }
    }
    axisEdit_->setStyleSheet(error.isEmpty() ? QString() : QStringLiteral("QLineEdit { border: 1px solid #c0392b; }"));
    axisEdit_->setStatusTip(error);
    const bool changed = text != axisShown_;
    if (changed && reportIt) report({ParamChange{"axis", axisShown_, text}});
    axisShown_ = text;
    if (changed) Q_EMIT stockPreviewChanged();
}

void PlanPanel::showSaliencyFile(const std::string& text, bool reportIt)
{
    const QString shown = QString::fromStdString(text);
    if (saliencyFileEdit_->text() != shown) saliencyFileEdit_->setText(shown);
    saliencyFileEdit_->setCursorPosition(0);
    if (text != saliencyShown_ && reportIt) report({ParamChange{"saliency-file", saliencyShown_, text}});
    saliencyShown_ = text;
}

// --- The saliency brush ----------------------------------------------------------------------

void PlanPanel::buildBrushBox(QGroupBox* box)
{
    auto* layout = new QVBoxLayout(box);
    layout->setContentsMargins(6, 4, 6, 4);
    layout->setSpacing(3);
    auto* row = new QHBoxLayout;
    brushButton_ = new QPushButton(tr("Paint"), box);
    brushButton_->setObjectName(QStringLiteral("brushButton"));
    brushButton_->setCheckable(true);
    brushButton_->setToolTip(tr("Paint important areas on the saliency view with the left mouse button (Shift: "
                                "erase); painted faces get saliency 1. Right drag zooms, middle drag pans."));
    brushRadius_ = new QDoubleSpinBox(box);
    brushRadius_->setObjectName(QStringLiteral("brushRadius"));
    brushRadius_->setRange(0.1, 100.0);
    brushRadius_->setDecimals(1);
    brushRadius_->setSingleStep(0.5);
    brushRadius_->setValue(3.0);
    brushRadius_->setSuffix(QStringLiteral(" mm"));
    brushRadius_->setToolTip(tr("Brush radius, mm on the planned (scaled) model: faces whose centre is this close "
                                "to the point under the mouse are painted"));
    brushErase_ = new QCheckBox(tr("Erase"), box);
    brushErase_->setObjectName(QStringLiteral("brushErase"));
    brushErase_->setToolTip(tr("Erase instead of paint: faces go back to their computed saliency"));
    row->addWidget(brushButton_);
    row->addWidget(new QLabel(tr("Radius"), box));
    row->addWidget(brushRadius_);
    row->addWidget(brushErase_);
    row->addStretch(1);
    layout->addLayout(row);
    auto* row2 = new QHBoxLayout;
    brushApply_ = new QPushButton(tr("Apply and re-plan"), box);
    brushApply_->setObjectName(QStringLiteral("brushApply"));
    brushApply_->setToolTip(tr("Write the painted saliency to a file, use it (saliency-file) and plan again: the "
                               "segmentation follows the painted areas (seed A.3.3, Fig. A.6d)"));
    brushClear_ = new QPushButton(tr("Clear"), box);
    brushClear_->setObjectName(QStringLiteral("brushClear"));
    brushClear_->setToolTip(tr("Remove all the paint of this plan"));
    brushStatus_ = new QLabel(box);
    brushStatus_->setObjectName(QStringLiteral("brushStatus"));
    brushStatus_->setWordWrap(true);
    row2->addWidget(brushApply_);
    row2->addWidget(brushClear_);
    row2->addWidget(brushStatus_, 1);
    layout->addLayout(row2);

    connect(brushButton_, &QPushButton::toggled, this, [this](bool on) {
        if (on && !saliencyView_->isChecked()) saliencyView_->setChecked(true);
        Q_EMIT brushToggled(on);
    });
    connect(brushRadius_, qOverload<double>(&QDoubleSpinBox::valueChanged), this,
            [this](double r) { Q_EMIT brushRadiusChanged(r); });
    connect(brushErase_, &QCheckBox::toggled, this, [this](bool on) { Q_EMIT brushEraseToggled(on); });
    connect(brushApply_, &QPushButton::clicked, this, [this] { Q_EMIT brushApplyRequested(); });
    connect(brushClear_, &QPushButton::clicked, this, [this] { Q_EMIT brushClearRequested(); });
    brushButton_->setEnabled(false);
    setBrushPainted(0, 0);
}

bool PlanPanel::brushActive() const { return brushButton_->isChecked(); }
double PlanPanel::brushRadius() const { return brushRadius_->value(); }
bool PlanPanel::brushErasing() const { return brushErase_->isChecked(); }

void PlanPanel::setBrushPainted(std::size_t painted, std::size_t faces)
{
    brushApply_->setEnabled(painted > 0);
    brushClear_->setEnabled(painted > 0);
    brushError_.clear();
    if (faces == 0) brushStatus_->setText(tr("<small>Plan first.</small>"));
    else if (painted == 0) brushStatus_->setText(tr("<small>Nothing painted.</small>"));
    else
        brushStatus_->setText(tr("<small>%1 of %2 faces painted</small>")
                                  .arg(QString::fromStdString(count(painted)), QString::fromStdString(count(faces))));
}

std::filesystem::path PlanPanel::applySaliency(std::span<const double> values, const std::filesystem::path& dir)
{
    std::filesystem::path file;
    try {
        file = writeBrushSaliency(values, dir);
    } catch (const core::Error& e) {
        brushError_ = QString::fromStdString(e.what());
        brushStatus_->setText(QStringLiteral("<small><font color='#c0392b'>%1</font></small>").arg(brushError_.toHtmlEscaped()));
        return {};
    }
    showSaliencyFile(file.string(), true);
    Q_EMIT planRequested();
    return file;
}

} // namespace fresa::app
