// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/plan_panel.hpp"

#include "gui/plan_worker.hpp"
#include "gui/param_editors.hpp"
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
#include <QLocale>
#include <QPainter>
#include <QPixmap>
#include <QPushButton>
#include <QRadioButton>
#include <QScrollArea>
#include <QSpinBox>
#include <QSplitter>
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
    formLayout->addStretch(1);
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
    connect(saliencyView_, &QRadioButton::toggled, this, [this](bool on) { Q_EMIT colouringChanged(on); });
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

    auto* splitter = new QSplitter(Qt::Vertical, this);
    auto* top = new QWidget(splitter);
    auto* topLayout = new QVBoxLayout(top);
    topLayout->setContentsMargins(0, 0, 0, 0);
    topLayout->addWidget(scroll, 1);
    topLayout->addLayout(buttons);
    splitter->addWidget(top);
    splitter->addWidget(results);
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

std::map<std::string, std::string> PlanPanel::values() const { return editors_.values(); }

cam::PlanParams PlanPanel::params() const
{
    cam::PlanParams p;
    editors_.forEach([&](const std::string& name, const std::string& text) { cam::setPlanParameter(p, name, text); });
    return p;
}

bool PlanPanel::setValue(const std::string& name, const std::string& text)
{
    return editors_.set(name, text, [](const std::string& n, const std::string& t) {
        cam::PlanParams check;
        cam::setPlanParameter(check, n, t); // throws UsageError naming the range
    });
}

void PlanPanel::resetToDefaults() { editors_.resetToDefaults(); }

bool PlanPanel::setQuietly(const std::string& name, const std::string& text)
{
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

void PlanPanel::clearOutcome()
{
    legend_->clear();
    summary_->setText(tr("<i>No plan yet: set the parameters and press Plan.</i>"));
    warnings_->clear();
    warningsArea_->hide();
    segmentationView_->setEnabled(false);
    saliencyView_->setEnabled(false);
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
}

} // namespace fresa::app
