// tetstream — parsing and planning of grid criteria; see field_criterion.h.
#include "tetstream/criteria/field_criterion.h"

#include <algorithm>
#include <charconv>
#include <cstdio>
#include <limits>

namespace tetstream {

SplitRule parse_split_rule(const std::string& text) {
    SplitRule r;
    std::string rest = text;
    const auto at = rest.find('@');
    if (at != std::string::npos) {
        r.grid = rest.substr(at + 1);
        rest = rest.substr(0, at);
        if (r.grid.empty()) throw GridError("split rule '" + text + "': empty grid name after '@'");
    }
    std::string name = rest, value;
    const auto colon = rest.find(':');
    if (colon != std::string::npos) {
        name = rest.substr(0, colon);
        value = rest.substr(colon + 1);
    }
    if (name == "crossing")
        r.test = SplitTest::crossing;
    else if (name == "surface")
        r.test = SplitTest::surface;
    else if (name == "error")
        r.test = SplitTest::error;
    else if (name == "size")
        r.test = SplitTest::size;
    else if (name == "deform")
        r.test = SplitTest::deform;
    else
        throw GridError("split rule '" + text + "': unknown criterion '" + name +
                        "' (crossing, surface, error, size, deform)");
    if (!value.empty()) {
        if (value.back() == '%') {
            if (r.test != SplitTest::error) throw GridError("split rule '" + text + "': only error takes a percentage");
            r.relative = true;
            value.pop_back();
        }
        const char* end = value.data() + value.size();
        auto [p, ec] = std::from_chars(value.data(), end, r.value);
        if (ec != std::errc() || p != end || !std::isfinite(r.value))
            throw GridError("split rule '" + text + "': '" + value + "' is not a number");
        if (r.relative) r.value *= 0.01;
    }
    if (r.test == SplitTest::size && !value.empty()) throw GridError("split rule '" + text + "': size takes no value");
    if ((r.test == SplitTest::error || r.test == SplitTest::deform) && value.empty())
        throw GridError("split rule '" + text + "': " + name + " needs a tolerance, e.g. " + name + ":0.01");
    if ((r.test == SplitTest::error || r.test == SplitTest::deform) && !(r.value > 0.0))
        throw GridError("split rule '" + text + "': the tolerance must be positive");
    return r;
}

namespace {

/// A rule over a grid with no values, or an iso value the grid never
/// reaches, tests nothing: the job would run and refine nothing, silently.
void check_meaningful(const SplitRule& r, const Field& field, const std::string& use) {
    const bool has_values =
        field.kind == FieldKind::scalar ? field.scalar->activeVoxelCount() > 0 : field.vector->activeVoxelCount() > 0;
    if (!has_values) throw GridError(use + ": " + field.label() + " has no active voxel: there is nothing to test");
    if (r.test != SplitTest::crossing && r.test != SplitTest::surface) return;
    const double lo = std::min(field.min_value, field.scalar->background() * (field.level_set ? -1.0 : 1.0)),
                 hi = std::max(field.max_value, field.scalar->background());
    if (!(r.value >= lo && r.value <= hi)) {
        char text[200];
        std::snprintf(text, sizeof text, ": the iso value %g lies outside the values of %s, %g to %g: no edge can "
                      "cross it", r.value, field.label().c_str(), lo, hi);
        throw GridError(use + text);
    }
}

}  // namespace

FieldPlan plan_fields(const std::vector<SplitRule>& rules, const GridSet& grids) {
    FieldPlan plan;
    plan.slot.assign(grids.fields().size(), -1);
    int next_slot = 0;
    for (const SplitRule& r : rules) {
        const bool vector = r.test == SplitTest::deform;
        const char* names[] = {"crossing", "surface", "error", "size", "deform"};
        const std::string use = std::string("split rule ") + names[static_cast<int>(r.test)];
        const auto f = static_cast<int>(grids.find(r.grid, vector ? FieldKind::vector : FieldKind::scalar, use));
        const Field& field = grids.fields()[f];
        if (r.test == SplitTest::surface && !field.level_set)
            throw GridError(use + " needs a signed distance, but " + field.label() +
                            " is not a level set grid (class " +
                            openvdb::GridBase::gridClassToString(field.scalar->getGridClass()) +
                            "); use crossing, or error for a general field");
        check_meaningful(r, field, use);
        if (plan.slot[f] < 0) {
            const int width = vector ? 3 : 1;
            if (next_slot + width > kMaxVertexAttributes)
                throw GridError(use + ": the criteria sample more than " + std::to_string(kMaxVertexAttributes) +
                                " values a vertex");
            plan.slot[f] = next_slot;
            next_slot += width;
            plan.sampled.push_back(f);
            if (vector)
                for (const char* c : {".x", ".y", ".z"})
                    plan.attribute_names.push_back(field.name + c);
            else
                plan.attribute_names.push_back(field.name);
        }
        double value = r.value;
        if (r.relative) value *= field.max_value - field.min_value;
        plan.rules.push_back({r.test, value, f});
    }
    // Cheap rules first: crossing needs no sample.
    std::stable_sort(plan.rules.begin(), plan.rules.end(), [](const FieldPlan::Rule& a, const FieldPlan::Rule& b) {
        return (a.test == SplitTest::crossing) > (b.test == SplitTest::crossing);
    });
    return plan;
}

FieldCriterion::FieldCriterion(const GridSet& grids, const FieldPlan& plan) : grids_(&grids), plan_(&plan) {
    bricks_.resize(grids.fields().size());
    for (int f : plan.sampled) {
        const Field& field = grids.fields()[f];
        // Bricks take index coordinates, which the sampler computes itself
        // only for a uniform scale (and translation).
        double inverse_scale;
        openvdb::Vec3d translation;
        if (field.kind == FieldKind::scalar &&
            ScalarSampler::uniform_map(field.scalar->transform(), inverse_scale, translation))
            bricks_[f] = std::make_shared<const BrickedGrid>(*field.scalar);
    }
    exteriors_.resize(grids.fields().size());
    for (const FieldPlan::Rule& r : plan.rules) {
        const Field& field = grids.fields()[r.field];
        if (r.test == SplitTest::surface && field.kind == FieldKind::scalar && field.level_set &&
            field.scalar->background() != 0.0 && !exteriors_[r.field])
            exteriors_[r.field] = std::make_shared<const BandExterior>(*field.scalar);
    }
    make_samplers();
}

FieldCriterion::FieldCriterion(const FieldCriterion& other)
    : grids_(other.grids_),
      plan_(other.plan_),
      bricks_(other.bricks_),
      exteriors_(other.exteriors_),
      marks_(other.marks_) {
    make_samplers();
}

void FieldCriterion::make_samplers() {
    samplers_.resize(grids_->fields().size());
    background_.assign(grids_->fields().size(), 0.0);
    surface_reach_.assign(grids_->fields().size(), std::numeric_limits<double>::infinity());
    for (int f : plan_->sampled) {
        const Field& field = grids_->fields()[f];
        if (field.kind == FieldKind::scalar) {
            samplers_[f].scalar = std::make_unique<ScalarSampler>(*field.scalar);
            if (bricks_[f]) {
                samplers_[f].scalar->bricks = bricks_[f].get();
                // Index-space bound times voxels per world unit; relative
                // margins of 1e-6, far above the rounding of any step.
                const double bound =
                    bricks_[f]->gradient_bound() * std::fabs(samplers_[f].scalar->inverse_scale) * (1.0 + 1e-6);
                if (std::isfinite(bound)) surface_reach_[f] = (1.0 + bound) * (1.0 + bound) * (1.0 + 1e-6);
            }
            background_[f] = std::fabs(field.scalar->background());
        } else {
            samplers_[f].vector = std::make_unique<VectorSampler>(*field.vector);
        }
    }
    if (plan_->sampled.size() == 1 && samplers_[plan_->sampled[0]].scalar) {
        single_field_ = plan_->sampled[0];
        single_slot_ = plan_->slot[single_field_];
        single_sampler_ = samplers_[single_field_].scalar.get();
        single_surface_ = plan_->rules.size() == 1 && plan_->rules[0].test == SplitTest::surface;
        single_iso_ = plan_->rules[0].value;
        settles_tetrahedra_ = single_surface_ && single_sampler_->bricks != nullptr;
    }
}

}  // namespace tetstream
