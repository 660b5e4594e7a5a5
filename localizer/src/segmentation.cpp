#include "localizer/segmentation.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fstream>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/ml.hpp>
#include <sstream>
#include <stdexcept>

#include "localizer/dataset.hpp"
#include "localizer/flat_forest.hpp"
#include "localizer/rng.hpp"
#include "localizer/semantics.hpp"
#include "ugvreg/check.hpp"

namespace localizer {
namespace fs = std::filesystem;

namespace {

constexpr const char* kFormat = "ugvreg-segmenter-2";

double unit_hash(std::uint64_t seed, std::uint64_t a, std::uint64_t b) {
  return to_unit(splitmix64(splitmix64(seed ^ splitmix64(a)) + b));
}

cv::Mat box(const cv::Mat& m, int k) {
  cv::Mat out;
  cv::blur(m, out, cv::Size(k, k), cv::Point(-1, -1), cv::BORDER_REFLECT);
  return out;
}

cv::Mat local_std(const cv::Mat& m, int k) {
  const cv::Mat mean = box(m, k);
  cv::Mat var = box(m.mul(m), k) - mean.mul(mean);
  var = cv::max(var, 0.0);
  cv::Mat out;
  cv::sqrt(var, out);
  return out;
}

cv::Mat gradient_magnitude(const cv::Mat& m) {
  cv::Mat dx, dy, mag;
  cv::Sobel(m, dx, CV_32F, 1, 0, 3, 1.0 / 8.0, 0.0, cv::BORDER_REFLECT);
  cv::Sobel(m, dy, CV_32F, 0, 1, 3, 1.0 / 8.0, 0.0, cv::BORDER_REFLECT);
  cv::magnitude(dx, dy, mag);
  return mag;
}

// Colour and texture features shared by both domains.
void colour_texture_features(const cv::Mat& bgr, std::vector<cv::Mat>& out) {
  cv::Mat f, lab;
  bgr.convertTo(f, CV_32F, 1.0 / 255.0);
  cv::cvtColor(f, lab, cv::COLOR_BGR2Lab);  // L in [0, 100], a, b in about [-128, 127]
  std::vector<cv::Mat> ch;
  cv::split(lab, ch);
  for (int k : {5, 15})
    for (const cv::Mat& c : ch) out.push_back(box(c, k));
  for (int k : {5, 15}) out.push_back(local_std(ch[0], k));
  const cv::Mat grad = gradient_magnitude(ch[0]);
  for (int k : {5, 15}) out.push_back(box(grad, k));
}

cv::Mat to_training_labels(const cv::Mat& dataset_labels, SegmentationDomain domain) {
  cv::Mat lut(1, 256, CV_8U);
  for (int i = 0; i < 256; ++i)
    lut.at<std::uint8_t>(i) = training_label(static_cast<std::uint8_t>(i), domain);
  cv::Mat out;
  cv::LUT(dataset_labels, lut, out);
  return out;
}

// Ground images are processed at `scale`: the image downsampled by area, labels by nearest.
LabelledImage scaled(const LabelledImage& im, SegmentationDomain domain, double scale) {
  if (domain == SegmentationDomain::kAerial || scale == 1.0) return im;
  const cv::Size size(std::max(1, static_cast<int>(std::lround(im.bgr.cols * scale))),
                      std::max(1, static_cast<int>(std::lround(im.bgr.rows * scale))));
  LabelledImage out;
  cv::resize(im.bgr, out.bgr, size, 0, 0, cv::INTER_AREA);
  if (!im.labels.empty()) cv::resize(im.labels, out.labels, size, 0, 0, cv::INTER_NEAREST);
  return out;
}

// Equal shares per class; what a rare class cannot fill goes to the others (water-filling).
std::map<int, double> keep_probabilities(const std::map<int, std::size_t>& counts, int samples) {
  std::vector<std::pair<std::size_t, int>> by_count;
  for (const auto& [c, n] : counts) by_count.push_back({n, c});
  std::sort(by_count.begin(), by_count.end());
  std::map<int, double> p;
  double left = samples;
  for (std::size_t i = 0; i < by_count.size(); ++i) {
    const double share = left / static_cast<double>(by_count.size() - i);
    const double take = std::min(share, static_cast<double>(by_count[i].first));
    p[by_count[i].second] = take / static_cast<double>(by_count[i].first);
    left -= take;
  }
  return p;
}

void check_image(const LabelledImage& im, bool need_labels) {
  if (im.bgr.empty() || im.bgr.type() != CV_8UC3)
    throw std::invalid_argument("segmenter: images must be CV_8UC3");
  if (need_labels && (im.labels.type() != CV_8U || im.labels.size() != im.bgr.size()))
    throw std::invalid_argument("segmenter: labels must be CV_8U of the image's size");
}

const char* domain_name(SegmentationDomain d) {
  return d == SegmentationDomain::kAerial ? "aerial" : "ground";
}

std::vector<std::string> split_csv(const std::string& line) {
  std::vector<std::string> cells;
  std::stringstream s(line);
  std::string cell;
  while (std::getline(s, cell, ',')) cells.push_back(cell);
  if (!line.empty() && line.back() == ',') cells.emplace_back();
  return cells;
}

}  // namespace

std::uint8_t training_label(std::uint8_t dataset_class, SegmentationDomain domain) {
  if (dataset_class == 0) return domain == SegmentationDomain::kGround ? kSkyLabel : kIgnoreLabel;
  if (dataset_class == kShadowLabel)
    return domain == SegmentationDomain::kAerial ? kShadowLabel : kIgnoreLabel;
  const std::uint8_t m = match_class(dataset_class);
  return m == kUnknownClass ? kIgnoreLabel : m;
}

bool SegmenterConfig::IsValid(std::string* why) const {
  auto fail = [why](const std::string& m) {
    if (why) *why = m;
    return false;
  };
  if (samples < 100 || samples > 2000000) return fail("samples must be in [100, 2e6]");
  if (num_trees < 1 || num_trees > 1000) return fail("num_trees must be in [1, 1000]");
  if (max_depth < 1 || max_depth > 30) return fail("max_depth must be in [1, 30]");
  if (min_sample_count < 1) return fail("min_sample_count must be >= 1");
  if (active_var_count < 1) return fail("active_var_count must be >= 1");
  if (mode_window_px < 1 || mode_window_px % 2 == 0 || mode_window_px > 31)
    return fail("mode_window_px must be odd, in [1, 31]");
  if (!(ground_scale > 0.05 && ground_scale <= 1.0))
    return fail("ground_scale must be in (0.05, 1]");
  return true;
}

int num_features(SegmentationDomain domain) {
  return domain == SegmentationDomain::kAerial ? 10 : 11;
}

cv::Mat pixel_features(const cv::Mat& bgr, SegmentationDomain domain) {
  CV_Assert(bgr.type() == CV_8UC3);
  std::vector<cv::Mat> planes;
  colour_texture_features(bgr, planes);
  if (domain == SegmentationDomain::kGround) {
    cv::Mat row(bgr.size(), CV_32F);
    for (int r = 0; r < row.rows; ++r) row.row(r).setTo(static_cast<float>((r + 0.5) / row.rows));
    planes.push_back(row);
  }
  cv::Mat merged;
  cv::merge(planes, merged);
  return merged.reshape(1, static_cast<int>(bgr.total()));
}

cv::Mat mode_filter(const cv::Mat& labels, int window_px) {
  CV_Assert(labels.type() == CV_8U && window_px >= 1 && window_px % 2 == 1);
  if (window_px == 1) return labels.clone();
  std::array<bool, 256> present{};
  for (int r = 0; r < labels.rows; ++r)
    for (int c = 0; c < labels.cols; ++c) present[labels.at<std::uint8_t>(r, c)] = true;
  cv::Mat best = labels.clone(), best_count(labels.size(), CV_32F, cv::Scalar(0));
  for (int l = 0; l < 255; ++l) {  // ascending: ties keep the smaller id
    if (!present[static_cast<std::size_t>(l)]) continue;
    cv::Mat indicator, count;
    cv::Mat(labels == l).convertTo(indicator, CV_32F, 1.0 / 255.0);
    cv::boxFilter(indicator, count, -1, cv::Size(window_px, window_px), cv::Point(-1, -1), false,
                  cv::BORDER_REFLECT);
    for (int r = 0; r < labels.rows; ++r) {
      const float* n = count.ptr<float>(r);
      float* bn = best_count.ptr<float>(r);
      std::uint8_t* b = best.ptr<std::uint8_t>(r);
      for (int c = 0; c < labels.cols; ++c)
        if (n[c] > bn[c] + 0.5f) bn[c] = n[c], b[c] = static_cast<std::uint8_t>(l);
    }
  }
  return best;
}

SegmenterModel SegmenterModel::train(const std::vector<LabelledImage>& images_in,
                                     SegmentationDomain domain, const SegmenterConfig& config) {
  ugvreg::validate(config, "segmenter config");
  if (images_in.empty()) throw std::invalid_argument("segmenter: no training images");
  std::vector<LabelledImage> images;
  for (const LabelledImage& im : images_in) {
    check_image(im, true);
    images.push_back(scaled(im, domain, config.ground_scale));
  }
  // Class counts, then a keep probability per class (stratified sampling).
  std::map<int, std::size_t> counts;
  for (const LabelledImage& im : images)
    for (int r = 0; r < im.labels.rows; ++r)
      for (int c = 0; c < im.labels.cols; ++c)
        if (im.labels.at<std::uint8_t>(r, c) != kIgnoreLabel)
          ++counts[im.labels.at<std::uint8_t>(r, c)];
  if (counts.size() < 2)
    throw std::invalid_argument("segmenter: training data needs at least two classes");
  const std::map<int, double> keep = keep_probabilities(counts, config.samples);

  const int nf = num_features(domain);
  cv::Mat samples(0, nf, CV_32F), responses(0, 1, CV_32S);
  for (std::size_t i = 0; i < images.size(); ++i) {
    const cv::Mat features = pixel_features(images[i].bgr, domain);
    const cv::Mat labels = images[i].labels.reshape(1, static_cast<int>(images[i].labels.total()));
    for (int p = 0; p < features.rows; ++p) {
      const int l = labels.at<std::uint8_t>(p);
      if (l == kIgnoreLabel ||
          unit_hash(config.seed, i, static_cast<std::uint64_t>(p)) >= keep.at(l))
        continue;
      samples.push_back(features.row(p));
      responses.push_back(l);
    }
  }
  cv::Mat var_type(1, nf + 1, CV_8U, cv::Scalar(cv::ml::VAR_ORDERED));
  var_type.at<std::uint8_t>(nf) = cv::ml::VAR_CATEGORICAL;
  const cv::Ptr<cv::ml::TrainData> data =
      cv::ml::TrainData::create(samples, cv::ml::ROW_SAMPLE, responses, cv::noArray(),
                                cv::noArray(), cv::noArray(), var_type);

  SegmenterModel model;
  model.domain_ = domain;
  model.mode_window_px_ = config.mode_window_px;
  model.ground_scale_ = domain == SegmentationDomain::kGround ? config.ground_scale : 1.0;
  model.forest_ = cv::ml::RTrees::create();
  model.forest_->setMaxDepth(config.max_depth);
  model.forest_->setMinSampleCount(config.min_sample_count);
  model.forest_->setRegressionAccuracy(0.0f);
  model.forest_->setUseSurrogates(false);
  model.forest_->setMaxCategories(16);
  model.forest_->setCalculateVarImportance(false);
  model.forest_->setActiveVarCount(std::min(config.active_var_count, nf));
  model.forest_->setTermCriteria(
      cv::TermCriteria(cv::TermCriteria::MAX_ITER, config.num_trees, 0.0));
  cv::theRNG().state = config.seed;  // RTrees draws its bootstrap samples and split variables here
  if (!model.forest_->train(data)) throw std::invalid_argument("segmenter: RTrees training failed");
  model.flat_ = std::make_shared<const FlatForest>(*model.forest_, FlatForest::inputs_of(*data));
  return model;
}

cv::Mat SegmenterModel::predict_features(const cv::Mat& features, cv::Size size) const {
  const cv::Mat predicted = flat_->predict(features);
  cv::Mat labels;
  predicted.convertTo(labels, CV_8U);
  return mode_filter(labels.reshape(1, size.height), mode_window_px_);
}

cv::Mat SegmenterModel::segment(const cv::Mat& bgr) const {
  check_image({bgr, {}}, false);
  if (domain_ == SegmentationDomain::kAerial)
    return predict_features(pixel_features(bgr, domain_), bgr.size());
  const LabelledImage small = scaled({bgr, {}}, domain_, ground_scale_);
  const cv::Mat labels = predict_features(pixel_features(small.bgr, domain_), small.bgr.size());
  if (labels.size() == bgr.size()) return labels;
  cv::Mat out;
  cv::resize(labels, out, bgr.size(), 0, 0, cv::INTER_NEAREST);
  return out;
}

namespace {

// Which source index cv::resize(INTER_NEAREST) reads for each of `to` destination indices when
// resizing `from` to `to` along one axis (found by resizing the indices themselves, so it is
// OpenCV's own rounding; the two axes are independent).
std::vector<int> nearest_source(int from, int to) {
  cv::Mat index(1, from, CV_32S), mapped;
  for (int i = 0; i < from; ++i) index.at<int>(i) = i;
  cv::resize(index, mapped, cv::Size(to, 1), 0, 0, cv::INTER_NEAREST);
  return std::vector<int>(mapped.begin<int>(), mapped.end<int>());
}

// borderInterpolate(i - r, n, BORDER_REFLECT) for i in [0, n + 2r): a window's reflected indices.
std::vector<int> reflected(int n, int r) {
  std::vector<int> out(static_cast<std::size_t>(n + 2 * r));
  for (int i = 0; i < n + 2 * r; ++i)
    out[static_cast<std::size_t>(i)] = cv::borderInterpolate(i - r, n, cv::BORDER_REFLECT);
  return out;
}

}  // namespace

std::vector<std::uint8_t> SegmenterModel::segment_at(const cv::Mat& bgr,
                                                     const std::vector<cv::Point>& pixels) const {
  check_image({bgr, {}}, false);
  for (const cv::Point& p : pixels)
    if (p.x < 0 || p.y < 0 || p.x >= bgr.cols || p.y >= bgr.rows)
      throw std::invalid_argument(
          "segment_at: pixel (" + std::to_string(p.x) + ", " + std::to_string(p.y) +
          ") outside the " + std::to_string(bgr.cols) + "x" + std::to_string(bgr.rows) + " image");
  // What segment() sees: the downscaled image, its size, and which of its pixels each image pixel
  // reads.
  const cv::Mat small =
      domain_ == SegmentationDomain::kAerial ? bgr : scaled({bgr, {}}, domain_, ground_scale_).bgr;
  const int w = small.cols, h = small.rows, r = mode_window_px_ / 2;
  std::vector<int> map_x, map_y;
  if (small.size() == bgr.size()) {
    map_x.resize(static_cast<std::size_t>(w));
    map_y.resize(static_cast<std::size_t>(h));
    for (int i = 0; i < w; ++i) map_x[static_cast<std::size_t>(i)] = i;
    for (int i = 0; i < h; ++i) map_y[static_cast<std::size_t>(i)] = i;
  } else {
    map_x = nearest_source(w, bgr.cols);
    map_y = nearest_source(h, bgr.rows);
  }
  const std::vector<int> wx = reflected(w, r), wy = reflected(h, r);

  // The mode filter's centres, then every pixel of their windows: the ones to predict.
  std::vector<cv::Point> centres;
  cv::Mat is_centre(h, w, CV_8U, cv::Scalar(0)), needed(h, w, CV_8U, cv::Scalar(0));
  for (const cv::Point& p : pixels) {
    const cv::Point c(map_x[static_cast<std::size_t>(p.x)], map_y[static_cast<std::size_t>(p.y)]);
    std::uint8_t& flag = is_centre.at<std::uint8_t>(c);
    if (flag) continue;
    flag = 1;
    centres.push_back(c);
    for (int dy = 0; dy <= 2 * r; ++dy) {
      std::uint8_t* row = needed.ptr<std::uint8_t>(wy[static_cast<std::size_t>(c.y + dy)]);
      for (int dx = 0; dx <= 2 * r; ++dx) row[wx[static_cast<std::size_t>(c.x + dx)]] = 1;
    }
  }
  std::vector<int> rows;  // feature rows (row-major pixel indices), in raster order
  for (int y = 0; y < h; ++y) {
    const std::uint8_t* row = needed.ptr<std::uint8_t>(y);
    for (int x = 0; x < w; ++x)
      if (row[x]) rows.push_back(y * w + x);
  }
  std::vector<float> predicted(rows.size());
  if (!rows.empty()) flat_->predict_rows(pixel_features(small, domain_), rows, predicted.data());
  cv::Mat labels(h, w, CV_8U, cv::Scalar(kIgnoreLabel));  // only the needed pixels are read
  for (std::size_t i = 0; i < rows.size(); ++i)
    labels.at<std::uint8_t>(rows[i]) =
        cv::saturate_cast<std::uint8_t>(predicted[i]);  // as convertTo(CV_8U)

  // mode_filter() at each centre: the smallest label of those (not kIgnoreLabel) most frequent
  // in the window, the pixel's own label when there are none.
  cv::Mat mode(h, w, CV_8U, cv::Scalar(0));
  std::array<int, 256> count{};
  std::vector<std::uint8_t> window(static_cast<std::size_t>((2 * r + 1) * (2 * r + 1)));
  for (const cv::Point& c : centres) {
    std::size_t k = 0;
    for (int dy = 0; dy <= 2 * r; ++dy) {
      const std::uint8_t* row = labels.ptr<std::uint8_t>(wy[static_cast<std::size_t>(c.y + dy)]);
      for (int dx = 0; dx <= 2 * r; ++dx) window[k++] = row[wx[static_cast<std::size_t>(c.x + dx)]];
    }
    for (std::uint8_t l : window) ++count[l];
    std::uint8_t best = labels.at<std::uint8_t>(c);
    int best_count = 0;
    for (std::uint8_t l : window) {
      if (l == kIgnoreLabel) continue;
      const int n = count[l];
      if (n > best_count || (n == best_count && l < best)) best = l, best_count = n;
    }
    for (std::uint8_t l : window) count[l] = 0;
    mode.at<std::uint8_t>(c) = best;
  }
  std::vector<std::uint8_t> out(pixels.size());
  for (std::size_t i = 0; i < pixels.size(); ++i)
    out[i] = mode.at<std::uint8_t>(map_y[static_cast<std::size_t>(pixels[i].y)],
                                   map_x[static_cast<std::size_t>(pixels[i].x)]);
  return out;
}

void SegmenterModel::save(const fs::path& file) const {
  const fs::path partial = file.string() + ".partial";
  try {
    cv::FileStorage out(partial.string(), cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
    if (!out.isOpened()) throw std::runtime_error(file.string() + ": cannot write");
    out << "format" << kFormat << "domain" << domain_name(domain_) << "num_features"
        << num_features(domain_) << "mode_window_px" << mode_window_px_ << "ground_scale"
        << ground_scale_;
    out << "forest"
        << "{";
    forest_->write(out);
    out << "}";
    out.release();
  } catch (const cv::Exception& e) {
    throw std::runtime_error(file.string() + ": cannot write the model: " + e.what());
  }
  std::error_code ec;
  fs::rename(partial, file, ec);
  if (ec) throw std::runtime_error(file.string() + ": cannot write: " + ec.message());
}

SegmenterModel SegmenterModel::load(const fs::path& file) {
  auto fail = [&file](const std::string& problem) {
    return std::runtime_error(file.string() + ": " + problem);
  };
  if (!fs::is_regular_file(file)) throw fail("model file not found");
  SegmenterModel model;
  try {
    cv::FileStorage in(file.string(), cv::FileStorage::READ | cv::FileStorage::FORMAT_YAML);
    if (!in.isOpened()) throw fail("cannot read");
    std::string format, domain;
    in["format"] >> format;
    if (format != kFormat)
      throw fail("not a segmenter model (expected 'format: " + std::string(kFormat) + "')");
    in["domain"] >> domain;
    if (domain != "aerial" && domain != "ground") throw fail("domain must be aerial or ground");
    model.domain_ = domain == "aerial" ? SegmentationDomain::kAerial : SegmentationDomain::kGround;
    in["mode_window_px"] >> model.mode_window_px_;
    in["ground_scale"] >> model.ground_scale_;
    if (model.mode_window_px_ < 1 || model.mode_window_px_ % 2 == 0 ||
        !(model.ground_scale_ > 0.05 && model.ground_scale_ <= 1.0))
      throw fail("mode_window_px or ground_scale out of range");
    model.forest_ = cv::ml::RTrees::create();
    model.forest_->read(in["forest"]);
    if (model.forest_->empty() || model.forest_->getVarCount() != num_features(model.domain_))
      throw fail("the forest is missing or has the wrong number of features");
    model.flat_ =
        std::make_shared<const FlatForest>(*model.forest_, FlatForest::inputs_of(in["forest"]));
  } catch (const cv::Exception& e) {
    throw fail(std::string("malformed model: ") + e.what());
  } catch (const std::invalid_argument& e) {
    throw fail(std::string("malformed model: ") + e.what());
  }
  return model;
}

std::vector<LabelledImage> read_training_set(const fs::path& dir, SegmentationDomain domain) {
  const fs::path manifest = dir / "manifest.csv";
  std::ifstream in(manifest);
  if (!in) throw DatasetError(manifest, "file not found");
  std::string line;
  if (!std::getline(in, line)) throw DatasetError(manifest, "empty file");
  const std::vector<std::string> header = split_csv(line);
  auto column = [&](const std::string& name) {
    const auto it = std::find(header.begin(), header.end(), name);
    if (it == header.end()) throw DatasetError(manifest, "no '" + name + "' column");
    return static_cast<std::size_t>(it - header.begin());
  };
  const std::size_t c_domain = column("domain"), c_rgb = column("rgb"), c_label = column("label");
  std::vector<LabelledImage> images;
  for (int row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    const std::vector<std::string> cells = split_csv(line);
    if (cells.size() != header.size())
      throw DatasetError(manifest, "row " + std::to_string(row) + " has the wrong number of cells");
    if (cells[c_domain] != domain_name(domain)) continue;
    LabelledImage im;
    im.bgr = read_image(dir / cells[c_rgb], cv::IMREAD_COLOR);
    const cv::Mat labels = read_image(dir / cells[c_label], cv::IMREAD_GRAYSCALE);
    if (labels.size() != im.bgr.size())
      throw DatasetError(dir / cells[c_label], "size differs from its image");
    im.labels = to_training_labels(labels, domain);
    images.push_back(std::move(im));
  }
  if (images.empty())
    throw DatasetError(manifest, std::string("no ") + domain_name(domain) + " images");
  return images;
}

}  // namespace localizer
