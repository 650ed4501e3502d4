// Fresa app — parameter editors (see param_editors.hpp).
// SPDX-License-Identifier: GPL-3.0-or-later
#include "gui/param_editors.hpp"

#include "fresa/core/error.hpp"

#include <QCheckBox>
#include <QComboBox>
#include <QDoubleSpinBox>
#include <QFormLayout>
#include <QGroupBox>
#include <QLabel>
#include <QLineEdit>
#include <QLocale>
#include <QSpinBox>
#include <QVBoxLayout>

#include <algorithm>
#include <climits>
#include <cmath>

namespace fresa::app {
namespace {

QString qs(const std::string& s) { return QString::fromStdString(s); }

/// Fewest decimals (1..10) that show `v` exactly as the C-locale text it parses from.
int decimalsFor(double v)
{
    if (!std::isfinite(v)) return 1;
    for (int d = 1; d < 10; ++d) {
        const double scale = std::pow(10.0, d);
        if (std::abs(std::round(v * scale) / scale - v) <= 1e-12 * std::max(1.0, std::abs(v))) return d;
    }
    return 10;
}

double parseDefault(const core::ParamInfo& info)
{
    try {
        return core::parseNumber(info.defaultText, info.name);
    } catch (const core::Error&) {
        return std::isfinite(info.min) ? info.min : 0.0;
    }
}

QLocale numberLocale()
{
    QLocale c = QLocale::c();
    c.setNumberOptions(QLocale::OmitGroupSeparator | QLocale::RejectGroupSeparator);
    return c;
}

} // namespace

QString displayUnit(const std::string& unit)
{
    if (unit == "deg") return QStringLiteral("°");
    return qs(unit);
}

QString parameterLabel(const std::string& name)
{
    QString label = qs(name);
    label.replace(QLatin1Char('-'), QLatin1Char(' '));
    if (!label.isEmpty()) label[0] = label[0].toUpper();
    return label;
}

ParamEditor addParamEditor(const core::ParamInfo& info, QWidget* parent, QFormLayout* rows)
{
    // The C locale: the GUI shows and reads numbers as the CLI and the files write them.
    const QLocale locale = numberLocale();
    QWidget* widget = nullptr;
    switch (info.type) {
    case core::ParamInfo::Type::Real: {
        auto* spin = new QDoubleSpinBox(parent);
        spin->setLocale(locale);
        const double value = parseDefault(info);
        const double lo = std::isfinite(info.min) ? info.min : -1e9;
        const double hi = std::isfinite(info.max) ? info.max : 1e9;
        // Enough decimals for the default and both ends of the range: a maximum such as
        // 359.999 deg shown with 2 decimals would round to 360, a value the table rejects.
        spin->setDecimals(std::max({2, decimalsFor(value), decimalsFor(lo), decimalsFor(hi)}));
        spin->setRange(lo, hi);
        // A step of a tenth of the default's order of magnitude (1 for 60 mm, 0.01 for
        // 0.5), or of the range's for a zero default.
        const double magnitude = value != 0.0 ? std::abs(value) : (hi - lo) / 10.0;
        spin->setSingleStep(std::max(std::pow(10.0, std::floor(std::log10(magnitude)) - 1.0),
                                     std::pow(10.0, -spin->decimals())));
        if (!info.unit.empty()) spin->setSuffix(QLatin1Char(' ') + displayUnit(info.unit));
        widget = spin;
        break;
    }
    case core::ParamInfo::Type::Integer: {
        auto* spin = new QSpinBox(parent);
        spin->setLocale(locale);
        spin->setRange(std::isfinite(info.min) ? static_cast<int>(std::max(info.min, double(INT_MIN))) : INT_MIN,
                       std::isfinite(info.max) ? static_cast<int>(std::min(info.max, double(INT_MAX))) : INT_MAX);
        if (!info.unit.empty()) spin->setSuffix(QLatin1Char(' ') + displayUnit(info.unit));
        widget = spin;
        break;
    }
    case core::ParamInfo::Type::Boolean: widget = new QCheckBox(parent); break;
    case core::ParamInfo::Type::Text: widget = new QLineEdit(parent); break;
    case core::ParamInfo::Type::Choice: {
        auto* combo = new QComboBox(parent);
        for (const auto& choice : info.choices) combo->addItem(qs(choice));
        widget = combo;
        break;
    }
    }
    widget->setObjectName(qs(info.name));
    const QString tip = QStringLiteral("<b>--%1</b><br>%2<br>Default: %3%4")
                            .arg(qs(info.name), qs(info.help).toHtmlEscaped(), qs(info.defaultText),
                                 info.unit.empty() ? QString() : QLatin1Char(' ') + displayUnit(info.unit));
    widget->setToolTip(tip);
    auto* label = new QLabel(parameterLabel(info.name), parent);
    label->setToolTip(tip);
    label->setBuddy(widget);
    rows->addRow(label, widget);
    return {info, widget};
}

void setParamEditorText(const ParamEditor& editor, const std::string& text)
{
    switch (editor.info.type) {
    case core::ParamInfo::Type::Real: {
        auto* spin = static_cast<QDoubleSpinBox*>(editor.widget);
        const double v = core::parseNumber(text, editor.info.name);
        if (decimalsFor(v) > spin->decimals()) spin->setDecimals(decimalsFor(v));
        spin->setValue(v);
        break;
    }
    case core::ParamInfo::Type::Integer:
        static_cast<QSpinBox*>(editor.widget)->setValue(static_cast<int>(core::parseNumber(text, editor.info.name)));
        break;
    case core::ParamInfo::Type::Boolean:
        static_cast<QCheckBox*>(editor.widget)->setChecked(text == "true" || text == "1" || text == "yes" || text == "on");
        break;
    case core::ParamInfo::Type::Text: static_cast<QLineEdit*>(editor.widget)->setText(qs(text)); break;
    case core::ParamInfo::Type::Choice: {
        auto* combo = static_cast<QComboBox*>(editor.widget);
        combo->setCurrentIndex(std::max(0, combo->findText(qs(text))));
        break;
    }
    }
}

std::string paramEditorText(const ParamEditor& editor)
{
    switch (editor.info.type) {
    case core::ParamInfo::Type::Real: return core::formatNumber(static_cast<QDoubleSpinBox*>(editor.widget)->value());
    case core::ParamInfo::Type::Integer: return std::to_string(static_cast<QSpinBox*>(editor.widget)->value());
    case core::ParamInfo::Type::Boolean: return static_cast<QCheckBox*>(editor.widget)->isChecked() ? "true" : "false";
    case core::ParamInfo::Type::Text: return static_cast<QLineEdit*>(editor.widget)->text().toStdString();
    case core::ParamInfo::Type::Choice: return static_cast<QComboBox*>(editor.widget)->currentText().toStdString();
    }
    return {};
}

void ParamEditors::add(const core::ParamInfo& info, QWidget* parent, QFormLayout* rows)
{
    editors_.push_back(addParamEditor(info, parent, rows));
}

void ParamEditors::addGrouped(const std::vector<core::ParamInfo>& infos, const std::map<std::string, QString>& groupOf,
                              QWidget* parent, QVBoxLayout* layout)
{
    QString current;
    QFormLayout* rows = nullptr;
    for (const core::ParamInfo& info : infos) {
        const auto found = groupOf.find(info.name);
        const QString title = found != groupOf.end() ? found->second : QObject::tr("Other");
        if (rows == nullptr || title != current) {
            auto* box = new QGroupBox(title, parent);
            rows = new QFormLayout(box);
            rows->setFieldGrowthPolicy(QFormLayout::AllNonFixedFieldsGrow);
            rows->setContentsMargins(6, 4, 6, 4);
            rows->setVerticalSpacing(3);
            layout->addWidget(box);
            current = title;
        }
        add(info, parent, rows);
    }
}

QWidget* ParamEditors::widget(const std::string& name) const
{
    for (const ParamEditor& e : editors_)
        if (e.info.name == name) return e.widget;
    return nullptr;
}

std::map<std::string, std::string> ParamEditors::values() const
{
    std::map<std::string, std::string> out;
    for (const ParamEditor& e : editors_) out[e.info.name] = paramEditorText(e);
    return out;
}

void ParamEditors::forEach(const std::function<void(const std::string&, const std::string&)>& f) const
{
    for (const ParamEditor& e : editors_) f(e.info.name, paramEditorText(e));
}

bool ParamEditors::set(const std::string& name, const std::string& text, const Check& check)
{
    for (const ParamEditor& e : editors_) {
        if (e.info.name != name) continue;
        check(name, text);
        setParamEditorText(e, text);
        return true;
    }
    return false;
}

void ParamEditors::resetToDefaults()
{
    std::vector<ParamChange> changes;
    batch_ = &changes;
    for (const ParamEditor& e : editors_) setParamEditorText(e, e.info.defaultText);
    batch_ = nullptr;
    if (!changes.empty() && onEdited_) onEdited_(changes);
}

void ParamEditors::watch(ParamEdited onEdited)
{
    onEdited_ = std::move(onEdited);
    shown_.clear();
    for (std::size_t i = 0; i < editors_.size(); ++i) {
        const ParamEditor& e = editors_[i];
        shown_.push_back(paramEditorText(e));
        QWidget* w = e.widget;
        const auto report = [this, i] { changed(i); };
        switch (e.info.type) {
        case core::ParamInfo::Type::Real:
            QObject::connect(static_cast<QDoubleSpinBox*>(w), qOverload<double>(&QDoubleSpinBox::valueChanged), w, report);
            break;
        case core::ParamInfo::Type::Integer:
            QObject::connect(static_cast<QSpinBox*>(w), qOverload<int>(&QSpinBox::valueChanged), w, report);
            break;
        case core::ParamInfo::Type::Boolean: QObject::connect(static_cast<QCheckBox*>(w), &QCheckBox::toggled, w, report); break;
        // A text field reports when the user is done with it, not per keystroke.
        case core::ParamInfo::Type::Text:
            QObject::connect(static_cast<QLineEdit*>(w), &QLineEdit::editingFinished, w, report);
            break;
        case core::ParamInfo::Type::Choice:
            QObject::connect(static_cast<QComboBox*>(w), qOverload<int>(&QComboBox::currentIndexChanged), w, report);
            break;
        }
    }
}

void ParamEditors::changed(std::size_t index)
{
    if (index >= shown_.size()) return;
    const std::string now = paramEditorText(editors_[index]);
    if (now == shown_[index]) return;
    ParamChange change{editors_[index].info.name, shown_[index], now};
    shown_[index] = now;
    if (quiet_ || !onEdited_) return;
    if (batch_ != nullptr) batch_->push_back(std::move(change));
    else onEdited_({change});
}

bool ParamEditors::setQuietly(const std::string& name, const std::string& text)
{
    for (std::size_t i = 0; i < editors_.size(); ++i) {
        if (editors_[i].info.name != name) continue;
        quiet_ = true;
        try {
            setParamEditorText(editors_[i], text);
        } catch (...) {
            quiet_ = false;
            throw;
        }
        quiet_ = false;
        if (i < shown_.size()) shown_[i] = paramEditorText(editors_[i]);
        return true;
    }
    return false;
}

} // namespace fresa::app
