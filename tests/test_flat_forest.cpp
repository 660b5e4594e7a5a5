// The flattened forest and the segmenter paths built on it: FlatForest gives exactly what
// cv::ml::RTrees::predict gives (trained forests, forests read from files, split thresholds hit
// exactly, NaN, infinities, missing values, vote ties); SegmenterModel::segment() gives exactly
// the RTrees-based segmentation (features, RTrees::predict, mode_filter, nearest upsampling,
// computed here from the model file); segment_at() gives exactly segment() at any pixel set, at
// borders and corners, for odd image sizes, mode windows 1, 3, 5 and both domains.

#include <tbb/global_control.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <string>
#include <thread>

#include "localizer/flat_forest.hpp"
#include "localizer/segmentation.hpp"
#include "temp_dir.hpp"

namespace fs = std::filesystem;
using namespace localizer;

namespace {

const fs::path& scratch() {
  static const fs::path dir = temp_path("test_flat_forest");
  fs::create_directories(dir);
  return dir;
}

// ---- forests trained directly with cv::ml -------------------------------------------------

// Samples whose class depends on the features through a few overlapping rules plus noise, so that
// the trees grow deep and every class shows up.
void random_problem(int n, int nv, const std::vector<int>& labels, std::uint64_t seed,
                    cv::Mat& samples, cv::Mat& responses) {
  cv::RNG rng(seed);
  samples.create(n, nv, CV_32F);
  responses.create(n, 1, CV_32S);
  for (int i = 0; i < n; ++i) {
    float* x = samples.ptr<float>(i);
    for (int v = 0; v < nv; ++v) x[v] = rng.uniform(-10.0f, 10.0f);
    int c = (x[0] > 0) + 2 * (x[1] + x[2] > 3) + (x[nv - 1] * x[0] > 20);
    if (rng.uniform(0.0, 1.0) < 0.25) c = rng.uniform(0, static_cast<int>(labels.size()));
    responses.at<int>(i) = labels[static_cast<std::size_t>(c) % labels.size()];
  }
}

cv::Ptr<cv::ml::TrainData> classification_data(const cv::Mat& samples, const cv::Mat& responses) {
  cv::Mat var_type(1, samples.cols + 1, CV_8U, cv::Scalar(cv::ml::VAR_ORDERED));
  var_type.at<std::uint8_t>(samples.cols) = cv::ml::VAR_CATEGORICAL;
  return cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, responses, cv::noArray(),
                                   cv::noArray(), cv::noArray(), var_type);
}

cv::Ptr<cv::ml::RTrees> train_forest(const cv::Ptr<cv::ml::TrainData>& data, int trees, int depth,
                                     std::uint64_t seed) {
  cv::Ptr<cv::ml::RTrees> forest = cv::ml::RTrees::create();
  forest->setMaxDepth(depth);
  forest->setMinSampleCount(2);
  forest->setRegressionAccuracy(0.0f);
  forest->setActiveVarCount(2);
  forest->setTermCriteria(cv::TermCriteria(cv::TermCriteria::MAX_ITER, trees, 0.0));
  cv::theRNG().state = seed;
  REQUIRE(forest->train(data));
  return forest;
}

// Test samples: random ones in and beyond the training range; each split's threshold exactly and
// one float either side of it in an otherwise random sample; and random samples with NaN,
// infinities, FLT_MAX (OpenCV's missing value), -FLT_MAX, signed zeros and a denormal.
cv::Mat test_samples(const cv::ml::DTrees& forest, int nv, std::uint64_t seed) {
  cv::RNG rng(seed);
  auto random_row = [&](float range) {
    cv::Mat row(1, nv, CV_32F);
    for (int v = 0; v < nv; ++v) row.at<float>(v) = rng.uniform(-range, range);
    return row;
  };
  cv::Mat out(0, nv, CV_32F);
  for (int i = 0; i < 1500; ++i) out.push_back(random_row(i % 3 == 0 ? 14.0f : 10.0f));
  const std::vector<cv::ml::DTrees::Split>& splits = forest.getSplits();
  for (std::size_t k = 0; k < splits.size(); k += std::max<std::size_t>(1, splits.size() / 1500)) {
    const float c = splits[k].c;
    for (float v : {c, std::nextafter(c, -FLT_MAX), std::nextafter(c, FLT_MAX)}) {
      cv::Mat row = random_row(10.0f);
      row.at<float>(splits[k].varIdx) = v;
      out.push_back(row);
    }
  }
  const float specials[] = {std::numeric_limits<float>::quiet_NaN(),
                            std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity(),
                            FLT_MAX,
                            -FLT_MAX,
                            0.0f,
                            -0.0f,
                            std::numeric_limits<float>::denorm_min()};
  for (float special : specials)
    for (int i = 0; i < 60; ++i) {
      cv::Mat row = random_row(10.0f);
      for (int v = 0; v < nv; ++v)
        if (rng.uniform(0, 3) == 0) row.at<float>(v) = special;
      out.push_back(row);
    }
  return out;
}

// RTrees::predict's answers, bit for bit.
void require_same_as_rtrees(const cv::ml::RTrees& rtrees, const FlatForest& flat,
                            const cv::Mat& samples) {
  cv::Mat expected;
  rtrees.predict(samples, expected);
  REQUIRE(expected.type() == CV_32F);
  const cv::Mat got = flat.predict(samples);
  REQUIRE(got.type() == CV_32F);
  REQUIRE(got.rows == samples.rows);
  int differ = 0;
  for (int i = 0; i < samples.rows; ++i)
    if (std::memcmp(expected.ptr<float>(i), got.ptr<float>(i), sizeof(float)) != 0) ++differ;
  CHECK(differ == 0);

  // The same through predict_rows, in a scrambled order with repeats.
  std::vector<int> rows;
  for (int i = samples.rows - 1; i >= 0; i -= 3) rows.push_back(i);
  rows.push_back(0);
  rows.push_back(0);
  std::vector<float> some(rows.size());
  flat.predict_rows(samples, rows, some.data());
  int rows_differ = 0;
  for (std::size_t i = 0; i < rows.size(); ++i)
    if (std::memcmp(&some[i], expected.ptr<float>(rows[i]), sizeof(float)) != 0) ++rows_differ;
  CHECK(rows_differ == 0);
}

// How many samples have two classes tied for the most votes (RTrees::getVotes).
int tied_samples(const cv::ml::RTrees& rtrees, const cv::Mat& samples) {
  cv::Mat votes;
  rtrees.getVotes(samples, votes, 0);
  int tied = 0;
  for (int i = 1; i < votes.rows; ++i) {
    std::vector<int> v(votes.ptr<int>(i), votes.ptr<int>(i) + votes.cols);
    std::sort(v.rbegin(), v.rend());
    tied += v.size() > 1 && v[0] == v[1];
  }
  return tied;
}

std::string forest_text(const cv::ml::RTrees& forest) {
  cv::FileStorage out(
      ".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  out << "forest"
      << "{";
  forest.write(out);
  out << "}";
  return out.releaseAndGetString();
}

// ---- SegmenterModel on synthetic images --------------------------------------------------

// Sky on top (ground images), smooth grey road, noisy green grass, brown ground and striped
// building blocks, so that a small forest's labels are speckled and the mode filter has work.
LabelledImage synthetic_image(cv::Size size, std::uint64_t seed, bool sky) {
  cv::RNG rng(seed);
  LabelledImage im;
  im.bgr = cv::Mat(size, CV_8UC3, cv::Scalar(120, 124, 128));
  im.labels = cv::Mat(size, CV_8U, cv::Scalar(1));
  const cv::Scalar colours[] = {{30, 110, 40}, {60, 90, 140}, {170, 160, 150}};
  const std::uint8_t classes[] = {3, 2, 4};
  for (int k = 0; k < 9; ++k) {
    const int i = k % 3;
    const cv::Rect r(rng.uniform(-5, size.width), rng.uniform(-5, size.height),
                     rng.uniform(4, size.width / 2 + 5), rng.uniform(4, size.height / 2 + 5));
    cv::rectangle(im.bgr, r, colours[i], -1);
    cv::rectangle(im.labels, r, cv::Scalar(classes[i]), -1);
  }
  if (sky) {
    const int rows = size.height / 4;
    im.bgr.rowRange(0, rows).setTo(cv::Scalar(235, 200, 170));
    im.labels.rowRange(0, rows).setTo(0);
  }
  cv::Mat noise(size, CV_8UC3);
  rng.fill(noise, cv::RNG::UNIFORM, cv::Scalar::all(0), cv::Scalar::all(60));
  cv::Mat textured = im.bgr + noise - cv::Scalar::all(30);
  textured.copyTo(im.bgr, im.labels != 1);
  return im;
}

SegmenterConfig config(int window, double scale) {
  SegmenterConfig c;
  c.samples = 3000;
  c.num_trees = 6;
  c.max_depth = 10;
  c.mode_window_px = window;
  c.ground_scale = scale;
  return c;
}

std::vector<LabelledImage> training_set(bool sky) {
  return {synthetic_image({90, 70}, 1, sky), synthetic_image({90, 70}, 2, sky),
          synthetic_image({70, 90}, 3, sky)};
}

// The RTrees-based segmentation, from the model file: what SegmenterModel::segment() computed
// before the flat forest (docs/SEGMENTATION.md).
struct Reference {
  cv::Ptr<cv::ml::RTrees> forest;
  SegmentationDomain domain = SegmentationDomain::kAerial;
  int window = 0;
  double scale = 1.0;

  explicit Reference(const fs::path& file) {
    cv::FileStorage in(file.string(), cv::FileStorage::READ);
    REQUIRE(in.isOpened());
    forest = cv::ml::RTrees::create();
    forest->read(in["forest"]);
    domain = static_cast<std::string>(in["domain"]) == "ground" ? SegmentationDomain::kGround
                                                                : SegmentationDomain::kAerial;
    in["mode_window_px"] >> window;
    in["ground_scale"] >> scale;
  }

  cv::Mat raw_labels(const cv::Mat& small) const {
    cv::Mat predicted, labels;
    forest->predict(pixel_features(small, domain), predicted);
    predicted.convertTo(labels, CV_8U);
    return labels.reshape(1, small.rows);
  }
  cv::Mat downscaled(const cv::Mat& bgr) const {
    if (domain == SegmentationDomain::kAerial || scale == 1.0) return bgr;
    cv::Mat small;
    cv::resize(bgr, small,
               cv::Size(std::max(1, static_cast<int>(std::lround(bgr.cols * scale))),
                        std::max(1, static_cast<int>(std::lround(bgr.rows * scale)))),
               0, 0, cv::INTER_AREA);
    return small;
  }
  cv::Mat segment(const cv::Mat& bgr) const {
    const cv::Mat labels = mode_filter(raw_labels(downscaled(bgr)), window);
    if (labels.size() == bgr.size()) return labels;
    cv::Mat out;
    cv::resize(labels, out, bgr.size(), 0, 0, cv::INTER_NEAREST);
    return out;
  }
};

int differing(const cv::Mat& a, const cv::Mat& b) { return cv::countNonZero(a != b); }

struct Trained {
  SegmenterModel model;
  fs::path file;
};

Trained trained(SegmentationDomain domain, int window, double scale) {
  const bool ground = domain == SegmentationDomain::kGround;
  Trained t{SegmenterModel::train(training_set(ground), domain, config(window, scale)), {}};
  t.file = scratch() / ((ground ? "ground_" : "aerial_") + std::to_string(window) + "_" +
                        std::to_string(scale) + ".yml");
  t.model.save(t.file);
  return t;
}

std::vector<std::uint8_t> labels_at(const cv::Mat& labels, const std::vector<cv::Point>& pixels) {
  std::vector<std::uint8_t> out;
  for (const cv::Point& p : pixels) out.push_back(labels.at<std::uint8_t>(p));
  return out;
}

}  // namespace

TEST_CASE("the flat forest predicts what RTrees::predict does, bit for bit") {
  struct Case {
    int trees, depth, classes;
  };
  // One tree (its leaf decides), even counts (ties), 2 to 5 classes, shallow and deep trees.
  const Case cases[] = {{1, 6, 3}, {2, 8, 5}, {4, 12, 4}, {6, 3, 5}, {11, 16, 2}, {40, 16, 5}};
  const std::vector<int> all_labels = {2, 3, 7, 11,
                                       200};  // not 0..n-1: labels map through class indices
  int ties = 0;
  for (const Case& c : cases) {
    CAPTURE(c.trees, c.depth, c.classes);
    const std::vector<int> labels(all_labels.begin(), all_labels.begin() + c.classes);
    cv::Mat samples, responses;
    random_problem(2000, 6, labels, static_cast<std::uint64_t>(c.trees * 100 + c.depth), samples,
                   responses);
    const cv::Ptr<cv::ml::TrainData> data = classification_data(samples, responses);
    const cv::Ptr<cv::ml::RTrees> rtrees = train_forest(data, c.trees, c.depth, 7);
    const FlatForest flat(*rtrees, FlatForest::inputs_of(*data));
    REQUIRE(flat.num_trees() == c.trees);
    REQUIRE(flat.num_vars() == 6);
    const cv::Mat test = test_samples(*rtrees, 6, 99);
    require_same_as_rtrees(*rtrees, flat, test);
    require_same_as_rtrees(*rtrees, flat, samples);
    if (c.trees % 2 == 0) ties += tied_samples(*rtrees, test);
  }
  CHECK(ties > 100);  // the tie rule was exercised
}

TEST_CASE("the flat forest answers the same on one thread and on several") {
  const std::vector<int> labels = {0, 1, 2, 3};
  cv::Mat samples, responses;
  random_problem(3000, 6, labels, 41, samples, responses);
  const cv::Ptr<cv::ml::TrainData> data = classification_data(samples, responses);
  const cv::Ptr<cv::ml::RTrees> rtrees = train_forest(data, 8, 12, 3);
  const FlatForest flat(*rtrees, FlatForest::inputs_of(*data));
  cv::Mat many;  // several of predict's 4096-sample chunks, and a short last one
  for (int k = 0; k < 7; ++k)
    many.push_back(test_samples(*rtrees, 6, 200 + static_cast<std::uint64_t>(k)));
  REQUIRE(many.rows > 3 * 4096);
  std::vector<int> rows;
  for (int r = many.rows - 1; r >= 0; r -= 3) rows.push_back(r);
  cv::Mat one;
  std::vector<float> one_rows(rows.size());
  {
    tbb::global_control single(tbb::global_control::max_allowed_parallelism, 1);
    one = flat.predict(many);
    flat.predict_rows(many, rows, one_rows.data());
  }
  tbb::global_control four(tbb::global_control::max_allowed_parallelism, 4);
  const cv::Mat several = flat.predict(many);
  std::vector<float> several_rows(rows.size());
  flat.predict_rows(many, rows, several_rows.data());
  CHECK(std::memcmp(one.ptr<float>(), several.ptr<float>(),
                    sizeof(float) * static_cast<std::size_t>(many.rows)) == 0);
  CHECK(one_rows == several_rows);
  require_same_as_rtrees(*rtrees, flat, many);
}

TEST_CASE("the flat forest of a forest read from a file predicts what RTrees::predict does") {
  cv::Mat samples, responses;
  random_problem(2000, 5, {0, 1, 4, 9}, 5, samples, responses);
  const cv::Ptr<cv::ml::RTrees> trained =
      train_forest(classification_data(samples, responses), 8, 12, 3);
  const std::string text = forest_text(*trained);

  auto read = [](const std::string& yaml, cv::Ptr<cv::ml::RTrees>& rtrees) {
    cv::FileStorage in(yaml, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    rtrees = cv::ml::RTrees::create();
    rtrees->read(in["forest"]);
    return FlatForest(*rtrees, FlatForest::inputs_of(in["forest"]));
  };
  const cv::Mat test = test_samples(*trained, 5, 4);

  SECTION("as written") {
    cv::Ptr<cv::ml::RTrees> rtrees;
    const FlatForest flat = read(text, rtrees);
    require_same_as_rtrees(*rtrees, flat, test);
  }
  SECTION("with inversed ('gt') splits, which RTrees::predict still takes as <=") {
    std::string edited = text;
    for (std::size_t at = edited.find("le:"), k = 0; at != std::string::npos;
         at = edited.find("le:", at + 3), ++k)
      if (k % 2 == 0) edited.replace(at, 3, "gt:");
    cv::Ptr<cv::ml::RTrees> rtrees;
    const FlatForest flat = read(edited, rtrees);
    const auto& splits = rtrees->getSplits();
    REQUIRE(std::count_if(splits.begin(), splits.end(),
                          [](const cv::ml::DTrees::Split& s) { return s.inversed; }) > 10);
    require_same_as_rtrees(*rtrees, flat, test);
  }
  SECTION("without missing-value substitutes: a missing value follows the default direction") {
    std::string edited = text;
    const std::size_t at = edited.find("missing_subst:");
    REQUIRE(at != std::string::npos);
    edited.erase(at, edited.find('\n', at) - at);
    cv::Ptr<cv::ml::RTrees> rtrees;
    const FlatForest flat = read(edited, rtrees);
    require_same_as_rtrees(*rtrees, flat, test);
    // And that is another answer than with substitutes for some samples with FLT_MAX.
    cv::Ptr<cv::ml::RTrees> with_subst;
    const FlatForest substituted = read(text, with_subst);
    CHECK(cv::countNonZero(flat.predict(test) != substituted.predict(test)) > 0);
  }
}

TEST_CASE("the flat forest rejects what it does not handle") {
  cv::Mat samples, responses;
  random_problem(500, 4, {1, 2, 3}, 8, samples, responses);
  CHECK_THROWS_AS(FlatForest::inputs_of(cv::FileNode()), std::invalid_argument);

  SECTION("categorical input variables") {
    cv::Mat cat = samples.clone();
    for (int i = 0; i < cat.rows; ++i) cat.at<float>(i, 0) = static_cast<float>(i % 3);
    cv::Mat var_type(1, 5, CV_8U, cv::Scalar(cv::ml::VAR_ORDERED));
    var_type.at<std::uint8_t>(0) = var_type.at<std::uint8_t>(4) = cv::ml::VAR_CATEGORICAL;
    const cv::Ptr<cv::ml::TrainData> data = cv::ml::TrainData::create(
        cat, cv::ml::ROW_SAMPLE, responses, cv::noArray(), cv::noArray(), cv::noArray(), var_type);
    CHECK_THROWS_AS(FlatForest::inputs_of(*data), std::invalid_argument);
    // (OpenCV 4.6 cannot train RTrees on these reliably: a file says variable 0 is categorical.)
    const cv::Ptr<cv::ml::RTrees> rtrees =
        train_forest(classification_data(samples, responses), 3, 5, 1);
    std::string text = forest_text(*rtrees);
    const std::size_t at = text.find("var_type: [ 0,");
    REQUIRE(at != std::string::npos);
    text[at + 12] = '1';
    cv::FileStorage in(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    CHECK_THROWS_AS(FlatForest::inputs_of(in["forest"]), std::invalid_argument);
  }
  SECTION("regression and untrained forests, class indices without labels, wrong samples") {
    cv::Mat value;
    responses.convertTo(value, CV_32F);
    const cv::Ptr<cv::ml::TrainData> regression =
        cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, value);
    CHECK_THROWS_AS(FlatForest::inputs_of(*regression), std::invalid_argument);
    const cv::Ptr<cv::ml::RTrees> rtrees = train_forest(regression, 3, 5, 1);
    CHECK_THROWS_AS(FlatForest(*rtrees, FlatForest::Inputs{{1, 2, 3}, {}}), std::invalid_argument);
    CHECK_THROWS_AS(FlatForest(*cv::ml::RTrees::create(), FlatForest::Inputs{{1, 2, 3}, {}}),
                    std::invalid_argument);

    const cv::Ptr<cv::ml::TrainData> data = classification_data(samples, responses);
    const cv::Ptr<cv::ml::RTrees> classifier = train_forest(data, 3, 5, 1);
    CHECK_THROWS_AS(FlatForest(*classifier, FlatForest::Inputs{{1, 2}, {}}), std::invalid_argument);
    CHECK_THROWS_AS(FlatForest(*classifier, FlatForest::Inputs{{1, 2, 3}, {0.0f}}),
                    std::invalid_argument);
    const FlatForest flat(*classifier, FlatForest::inputs_of(*data));
    CHECK_THROWS_AS(flat.predict(cv::Mat(3, 5, CV_32F, cv::Scalar(0))), std::invalid_argument);
    CHECK_THROWS_AS(flat.predict(cv::Mat(3, 4, CV_64F, cv::Scalar(0))), std::invalid_argument);
    std::vector<float> out(1);
    CHECK_THROWS_AS(flat.predict_rows(samples, {samples.rows}, out.data()), std::invalid_argument);
    CHECK(flat.predict(cv::Mat(0, 4, CV_32F)).rows == 0);
  }
}

TEST_CASE("segment() gives exactly the RTrees-based segmentation") {
  struct Case {
    SegmentationDomain domain;
    int window;
    double scale;
  };
  const Case cases[] = {{SegmentationDomain::kGround, 5, 0.5},
                        {SegmentationDomain::kGround, 3, 0.37},
                        {SegmentationDomain::kGround, 1, 1.0},
                        {SegmentationDomain::kAerial, 5, 1.0}};
  for (const Case& c : cases) {
    CAPTURE(c.domain == SegmentationDomain::kGround, c.window, c.scale);
    const Trained t = trained(c.domain, c.window, c.scale);
    const Reference reference(t.file);
    const SegmenterModel loaded = SegmenterModel::load(t.file);
    for (const cv::Size size : {cv::Size(97, 75), cv::Size(64, 48), cv::Size(5, 3)}) {
      CAPTURE(size);
      const LabelledImage im = synthetic_image(size, 40 + static_cast<std::uint64_t>(size.width),
                                               c.domain == SegmentationDomain::kGround);
      const cv::Mat expected = reference.segment(im.bgr);
      CHECK(differing(t.model.segment(im.bgr), expected) == 0);
      CHECK(differing(loaded.segment(im.bgr), expected) == 0);
      if (size.width == 97 &&
          c.window > 1) {  // the mode filter changed labels here, borders included
        const cv::Mat raw = reference.raw_labels(reference.downscaled(im.bgr));
        const cv::Mat filtered = mode_filter(raw, c.window);
        CHECK(differing(raw, filtered) > 0);
        const int last_row = raw.rows - 1, last_col = raw.cols - 1;
        CHECK(differing(raw.row(0), filtered.row(0)) +
                  differing(raw.row(last_row), filtered.row(last_row)) +
                  differing(raw.col(0), filtered.col(0)) +
                  differing(raw.col(last_col), filtered.col(last_col)) >
              0);
      }
    }
  }
}

TEST_CASE("segment_at() gives exactly segment() at the pixels asked for") {
  struct Case {
    SegmentationDomain domain;
    int window;
    double scale;
  };
  const Case cases[] = {
      {SegmentationDomain::kGround, 5, 0.5}, {SegmentationDomain::kGround, 3, 0.5},
      {SegmentationDomain::kGround, 1, 0.5}, {SegmentationDomain::kGround, 5, 0.37},
      {SegmentationDomain::kGround, 3, 1.0}, {SegmentationDomain::kAerial, 5, 1.0},
      {SegmentationDomain::kAerial, 3, 1.0}, {SegmentationDomain::kAerial, 1, 1.0}};
  for (const Case& c : cases) {
    CAPTURE(c.domain == SegmentationDomain::kGround, c.window, c.scale);
    const Trained t = trained(c.domain, c.window, c.scale);
    // Odd sizes (the downscaled size rounds), an even one, and images smaller than the window.
    for (const cv::Size size :
         {cv::Size(61, 47), cv::Size(40, 30), cv::Size(7, 5), cv::Size(3, 2), cv::Size(1, 1)}) {
      CAPTURE(size);
      const LabelledImage im = synthetic_image(size, 7 + static_cast<std::uint64_t>(size.area()),
                                               c.domain == SegmentationDomain::kGround);
      const cv::Mat full = t.model.segment(im.bgr);

      // Every pixel at once.
      std::vector<cv::Point> all;
      for (int y = 0; y < size.height; ++y)
        for (int x = 0; x < size.width; ++x) all.push_back({x, y});
      CHECK(t.model.segment_at(im.bgr, all) == labels_at(full, all));

      // Each border pixel on its own (the four borders, the corners among them): only its own
      // reflected mode window is predicted.
      int border_mismatches = 0;
      for (const cv::Point& p : all)
        if (p.x == 0 || p.y == 0 || p.x == size.width - 1 || p.y == size.height - 1)
          border_mismatches += t.model.segment_at(im.bgr, {p}) != labels_at(full, {p});
      CHECK(border_mismatches == 0);

      // Random small sets, with repeats, in any order.
      cv::RNG rng(static_cast<std::uint64_t>(size.area()) * 31 +
                  static_cast<std::uint64_t>(c.window));
      int set_mismatches = 0;
      for (int k = 0; k < 40; ++k) {
        std::vector<cv::Point> some;
        for (int i = rng.uniform(1, 12); i > 0; --i)
          some.push_back(
              all[static_cast<std::size_t>(rng.uniform(0, static_cast<int>(all.size())))]);
        if (k % 4 == 0) some.push_back(some.front());
        set_mismatches += t.model.segment_at(im.bgr, some) != labels_at(full, some);
      }
      CHECK(set_mismatches == 0);
    }
  }
}

TEST_CASE("segment_at() checks its pixels and image") {
  const Trained t = trained(SegmentationDomain::kGround, 5, 0.5);
  const LabelledImage im = synthetic_image({31, 21}, 3, true);
  CHECK(t.model.segment_at(im.bgr, {}).empty());
  for (const cv::Point p : {cv::Point(-1, 0), cv::Point(0, -1), cv::Point(31, 0), cv::Point(0, 21)})
    CHECK_THROWS_AS(t.model.segment_at(im.bgr, {{0, 0}, p}), std::invalid_argument);
  CHECK_THROWS_AS(t.model.segment_at(cv::Mat(), {{0, 0}}), std::invalid_argument);
  cv::Mat grey(21, 31, CV_8U, cv::Scalar(0));
  CHECK_THROWS_AS(t.model.segment_at(grey, {{0, 0}}), std::invalid_argument);
}

TEST_CASE("segment() and segment_at() may run on several threads at once") {
  const Trained t = trained(SegmentationDomain::kGround, 5, 0.5);
  const LabelledImage im = synthetic_image({80, 60}, 11, true);
  const cv::Mat expected = t.model.segment(im.bgr);
  std::vector<cv::Point> pixels;
  for (int y = 0; y < 60; y += 3)
    for (int x = y % 7; x < 80; x += 5) pixels.push_back({x, y});
  const std::vector<std::uint8_t> expected_at = labels_at(expected, pixels);
  std::vector<int> wrong(4, 0);
  std::vector<std::thread> threads;
  for (std::size_t k = 0; k < wrong.size(); ++k)
    threads.emplace_back([&, k] {
      for (int i = 0; i < 5; ++i) {
        wrong[k] += cv::countNonZero(t.model.segment(im.bgr) != expected) > 0;
        wrong[k] += t.model.segment_at(im.bgr, pixels) != expected_at;
      }
    });
  for (std::thread& th : threads) th.join();
  CHECK(wrong == std::vector<int>(4, 0));
}
