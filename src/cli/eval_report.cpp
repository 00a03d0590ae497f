#include "mlg_stereo/cli/eval_report.hpp"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <sstream>

namespace mlg_stereo {
namespace {

const DisparityMetrics& metrics_of(const EvalPairResult& p, PixelSet set) {
  return set == PixelSet::All ? p.all : set == PixelSet::NonOccluded ? p.nonocc : p.sgbm_answers;
}

const MetricsAccumulator& accumulator_of(const EvalColumn& c, PixelSet set) {
  return set == PixelSet::All ? c.all : set == PixelSet::NonOccluded ? c.nonocc : c.sgbm_answers;
}

bool scored_on(const EvalPairResult& p, PixelSet set) {
  return p.has_truth && (set != PixelSet::NonOccluded || p.has_nonocc);
}

std::string row(const std::string& pair, const std::string& column, const std::string& range,
                const DisparityMetrics& m, double ms) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << "| " << pair << " | " << column << " | " << range << " | " << m.epe
    << " | " << m.bad_0_5 << " | " << m.bad_1 << " | " << m.bad_2 << " | " << m.bad_3 << " | " << m.d1 << " | "
    << 100.0 * m.density << " | " << std::setprecision(0) << ms << " |\n";
  return o.str();
}

// "32" when every pair got the same range, "32-64" otherwise.
std::string range_text(const std::vector<EvalPairResult>& pairs) {
  int lo = 0, hi = 0;
  for (const auto& p : pairs) {
    if (p.range <= 0) continue;
    lo = lo == 0 ? p.range : std::min(lo, p.range);
    hi = std::max(hi, p.range);
  }
  return lo == hi ? std::to_string(lo) : std::to_string(lo) + "-" + std::to_string(hi);
}

std::string table(const std::vector<EvalColumn>& columns, PixelSet set) {
  std::string t =
      "| pair | backend | range px | EPE px | bad 0.5 % | bad 1 % | bad 2 % | bad 3 % | D1 % | density % | time ms |\n"
      "|---|---|---|---|---|---|---|---|---|---|---|\n";
  const size_t n = columns.front().pairs.size();
  for (size_t i = 0; i < n; ++i) {
    for (const auto& c : columns) {
      const auto& p = c.pairs[i];
      if (scored_on(p, set)) t += row(p.pair, c.name, std::to_string(p.range), metrics_of(p, set), p.ms);
    }
  }
  for (const auto& c : columns) {
    double ms = 0;
    int64_t scored = 0;
    for (const auto& p : c.pairs) ms += scored_on(p, set) ? p.ms : 0.0, scored += scored_on(p, set);
    t += row("**mean of " + std::to_string(scored) + "**", c.name, range_text(c.pairs),
             accumulator_of(c, set).mean_per_pair(), ms / static_cast<double>(std::max<int64_t>(scored, 1)));
  }
  return t;
}

std::string photometric_row(const std::string& pair, const std::string& column, int range, const PhotometricMetrics& m,
                            double ms) {
  std::ostringstream o;
  o << std::fixed << std::setprecision(2) << "| " << pair << " | " << column << " | " << range << " | "
    << m.photometric_error << " | " << m.lr_consistency << " | " << 100.0 * m.density << " | " << std::setprecision(0)
    << ms << " |\n";
  return o.str();
}

PhotometricMetrics mean_photometric(const EvalColumn& c, double* ms, int64_t* count) {
  PhotometricMetrics mean;
  int64_t n = 0;
  double total_ms = 0;
  for (const auto& p : c.pairs) {
    if (p.has_truth) continue;
    mean.photometric_error += p.photometric.photometric_error;
    mean.lr_consistency += p.photometric.lr_consistency;
    mean.density += p.photometric.density;
    total_ms += p.ms;
    ++n;
  }
  const double k = 1.0 / static_cast<double>(std::max<int64_t>(n, 1));
  mean.photometric_error *= k, mean.lr_consistency *= k, mean.density *= k;
  *ms = total_ms * k;
  *count = n;
  return mean;
}

// Pairs without ground truth (baseline columns have none: they are made from ground-truth pairs only).
std::string photometric_table(const std::vector<EvalColumn>& columns) {
  std::string t = "| pair | backend | range px | photometric error (grey levels) | LR consistency % | density % | time ms |\n"
                  "|---|---|---|---|---|---|---|\n";
  for (size_t i = 0; i < columns.front().pairs.size(); ++i) {
    for (const auto& c : columns) {
      const auto& p = c.pairs[i];
      if (!p.has_truth && !c.baseline) t += photometric_row(p.pair, c.name, p.range, p.photometric, p.ms);
    }
  }
  for (const auto& c : columns) {
    if (c.baseline) continue;
    double ms = 0;
    int64_t n = 0;
    const auto mean = mean_photometric(c, &ms, &n);
    if (n > 0) t += photometric_row("**mean of " + std::to_string(n) + "**", c.name, 0, mean, ms);
  }
  return t;
}

JsonValue metrics_json(const DisparityMetrics& m) {
  JsonValue j = JsonValue::object();
  auto num = [](double v) { return std::isfinite(v) ? JsonValue(v) : JsonValue(); };
  j["epe"] = num(m.epe);
  j["bad_0_5"] = num(m.bad_0_5);
  j["bad_1"] = num(m.bad_1);
  j["bad_2"] = num(m.bad_2);
  j["bad_3"] = num(m.bad_3);
  j["d1"] = num(m.d1);
  j["density"] = num(m.density);
  j["evaluated_pixels"] = m.evaluated_pixels;
  return j;
}

JsonValue pair_json(const EvalPairResult& p) {
  JsonValue j = JsonValue::object();
  j["pair"] = p.pair;
  j["range"] = static_cast<int64_t>(p.range);
  if (p.has_truth) {
    j["all"] = metrics_json(p.all);
    if (p.has_nonocc) j["nonocc"] = metrics_json(p.nonocc);
    j["sgbm_answers"] = metrics_json(p.sgbm_answers);
  } else {
    j["photometric_error"] = p.photometric.photometric_error;
    j["lr_consistency"] = p.photometric.lr_consistency;
    j["density"] = p.photometric.density;
  }
  j["ms"] = p.ms;
  j["scale"] = p.scale;
  return j;
}

}  // namespace

void EvalColumn::add(EvalPairResult p) {
  if (p.has_truth) {
    p.all = all.add(p.all_counts);
    if (p.has_nonocc) p.nonocc = nonocc.add(p.nonocc_counts);
    p.sgbm_answers = sgbm_answers.add(p.sgbm_answers_counts);
  }
  pairs.push_back(std::move(p));
}

std::string eval_markdown(const EvalReportHeader& h, const std::vector<EvalColumn>& columns) {
  std::string md = "# " + h.dataset + " (" + h.root + "), " + std::to_string(h.iterations) + " iterations, range " +
                   (h.given_range > 0 ? std::to_string(h.given_range) + " input px (given)"
                                      : std::string("the set's own per pair (column 'range px')")) +
                   ", scale " + h.scale + "\n\nSettings: " + describe_settings(h.settings) + "\n\n";
  for (const auto& c : columns) md += "- " + c.name + ": " + c.description + "\n";
  const auto& first = columns.front().pairs;
  const bool any_truth = std::any_of(first.begin(), first.end(), [](const EvalPairResult& p) { return p.has_truth; });
  const bool any_without = std::any_of(first.begin(), first.end(), [](const EvalPairResult& p) { return !p.has_truth; });
  const std::string holes = h.holes_are_errors ? " (holes count as errors)" : "";
  if (any_truth) md += "\n## All pixels with ground truth" + holes + "\n\n" + table(columns, PixelSet::All);
  if (columns.front().nonocc.pairs() > 0) {
    md += "\n## Non-occluded pixels" + holes + "\n\n" + table(columns, PixelSet::NonOccluded);
  }
  if (any_truth) {
    md += "\n## Pixels SGBM answers" + holes + "\n\nGround-truth pixels where SGBM (preset " + h.sgbm_reference +
          ", same range) has an estimate.\n\n" +
          table(columns, PixelSet::SgbmAnswers);
  }
  if (any_without) md += "\n## Pairs without ground truth\n\n" + photometric_table(columns);
  return md;
}

JsonValue eval_json(const EvalReportHeader& h, const std::vector<EvalColumn>& columns) {
  JsonValue j = JsonValue::object();
  j["dataset"] = h.dataset;
  j["root"] = h.root;
  j["iterations"] = static_cast<int64_t>(h.iterations);
  j["given_range"] = static_cast<int64_t>(h.given_range);
  j["scale"] = h.scale;
  j["holes_are_errors"] = h.holes_are_errors;
  j["sgbm_reference"] = h.sgbm_reference;
  JsonValue settings = JsonValue::object();
  for (const auto& row : match_setting_table()) settings[row.name] = setting_value(h.settings, row.name);
  j["settings"] = settings;
  JsonValue backends = JsonValue::object();
  for (const auto& c : columns) {
    JsonValue b = JsonValue::object();
    b["matcher"] = c.description;
    if (c.all.pairs() > 0) {
      b["mean"] = metrics_json(c.all.mean_per_pair());
      b["pixel_weighted"] = metrics_json(c.all.pixel_weighted());
      b["mean_sgbm_answers"] = metrics_json(c.sgbm_answers.mean_per_pair());
    }
    if (c.nonocc.pairs() > 0) b["mean_nonocc"] = metrics_json(c.nonocc.mean_per_pair());
    JsonValue pairs = JsonValue::array();
    for (const auto& p : c.pairs) {
      if (p.has_truth || !c.baseline) pairs.push_back(pair_json(p));
    }
    b["pairs"] = pairs;
    backends[c.name] = b;
  }
  j["backends"] = backends;
  return j;
}

}  // namespace mlg_stereo
