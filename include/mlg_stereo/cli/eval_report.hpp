// What `mlg_stereo eval` measured, and its Markdown and JSON reports. Scoring is in evaluation/; this file
// only holds and formats the figures.
#pragma once

#include <string>
#include <vector>

#include "mlg_stereo/common/frame_settings_table.hpp"
#include "mlg_stereo/common/json.hpp"
#include "mlg_stereo/evaluation/metrics.hpp"
#include "mlg_stereo/evaluation/photometric_metrics.hpp"

namespace mlg_stereo {

// The three pixel sets a pair with ground truth is scored on.
enum class PixelSet { All, NonOccluded, SgbmAnswers };

struct EvalPairResult {
  std::string pair;
  bool has_truth = false;
  // What scoring counted; EvalColumn::add finalises them into the metrics (holes as the run says).
  DisparityErrorCounts all_counts, nonocc_counts, sgbm_answers_counts;
  DisparityMetrics all, nonocc, sgbm_answers;
  bool has_nonocc = false;
  PhotometricMetrics photometric;  // pairs without ground truth
  int range = 0;                   // disparity range given to the backend, input px
  double ms = 0;
  double scale = 1;
};

// One column of the report: a backend run, or a baseline made from other columns' results.
struct EvalColumn {
  std::string name;         // "sgbm", "mlg", "mlg:<model stem>", "sgbm filled", "sgbm+mlg"
  std::string description;  // the matcher's name, or how the baseline is made
  bool baseline = false;    // made from ground-truth pairs only: no photometric rows
  std::vector<EvalPairResult> pairs;
  MetricsAccumulator all, nonocc, sgbm_answers;
  explicit EvalColumn(bool holes_are_errors) : all(holes_are_errors), nonocc(holes_are_errors), sgbm_answers(holes_are_errors) {}
  void add(EvalPairResult p);  // finalises p's counts
};

struct EvalReportHeader {
  std::string dataset, root, scale;
  int iterations = 0;
  int given_range = 0;  // --max-disp, 0 when each pair got its set's own range
  bool holes_are_errors = true;
  MatchSettings settings;  // every per-frame setting the columns ran with (max_disparity: see given_range)
  std::string sgbm_reference = "opencv";  // the SGBM preset whose answered pixels are "the pixels SGBM answers"
};

std::string eval_markdown(const EvalReportHeader& header, const std::vector<EvalColumn>& columns);
JsonValue eval_json(const EvalReportHeader& header, const std::vector<EvalColumn>& columns);

}  // namespace mlg_stereo
