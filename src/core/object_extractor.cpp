#include "v2x_perception/core/object_extractor.hpp"

// STL
#include <algorithm>
#include <stdexcept>

// OpenCV
#include <opencv2/imgproc.hpp>

namespace v2x_perception
{
std::string ObjectExtractorParams::validate() const
{
  if (!(seed_probability > 0.0 && seed_probability <= 1.0))
    return "seed_probability must lie in (0, 1]";
  if (min_cells < 1)
    return "min_cells must be >= 1";
  if (connectivity != 4 && connectivity != 8)
    return "connectivity must be 4 or 8";
  if (max_gap_cells < 0 || max_gap_cells > 50)
    return "max_gap_cells must lie in [0, 50]";
  return "";
}

ObjectExtractor::ObjectExtractor(const ObjectExtractorParams& params) : params_(params)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("ObjectExtractor: " + err);
}

std::vector<DetectedObject> ObjectExtractor::extract(const GridGeometry& g, const std::vector<float>& p) const
{
  std::vector<DetectedObject> objects;
  if (!g.valid() || p.size() != g.size())
    return objects;
  const float seed = static_cast<float>(params_.seed_probability);
  int x0 = g.width, y0 = g.height, x1 = -1, y1 = -1;
  for (int y = 0; y < g.height; ++y)
  {
    const float* row = &p[g.linear(0, y)];
    for (int x = 0; x < g.width; ++x)
      if (row[x] >= seed)
      {
        x0 = std::min(x0, x);
        x1 = std::max(x1, x);
        y0 = std::min(y0, y);
        y1 = std::max(y1, y);
      }
  }
  if (x1 < 0)
    return objects;
  const int w = x1 - x0 + 1, h = y1 - y0 + 1;
  cv::Mat mask(h, w, CV_8U);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      mask.at<uint8_t>(y, x) = p[g.linear(x0 + x, y0 + y)] >= seed ? 255 : 0;
  // Bridge gaps: label the mask dilated by max_gap_cells towards -x and -y (a cell then touches
  // any seed up to max_gap_cells empty cells away), keep the labels of the seed cells only.
  cv::Mat bridged = mask;
  const int gap = params_.max_gap_cells;
  if (gap > 0)
  {
    cv::Mat padded;
    cv::copyMakeBorder(mask, padded, gap, gap, gap, gap, cv::BORDER_CONSTANT, 0);
    cv::dilate(padded, padded, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(gap + 1, gap + 1)),
               cv::Point(0, 0));
    bridged = padded(cv::Rect(gap, gap, w, h)).clone();
  }
  cv::Mat labels, stats, centroids;
  const int n = cv::connectedComponentsWithStats(bridged, labels, stats, centroids, params_.connectivity, CV_32S);
  // Label 0 is the background; map every other label to an output slot (or -1: too small).
  std::vector<int> seeds(n, 0), slot(n, -1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      if (mask.at<uint8_t>(y, x))
        ++seeds[labels.at<int>(y, x)];
  for (int l = 1; l < n; ++l)
    if (seeds[l] >= params_.min_cells)
    {
      slot[l] = static_cast<int>(objects.size());
      objects.emplace_back();
      objects.back().cells.reserve(seeds[l]);
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
    {
      const int s = mask.at<uint8_t>(y, x) ? slot[labels.at<int>(y, x)] : -1;
      if (s >= 0)
        objects[s].cells.push_back({ x0 + x, y0 + y, p[g.linear(x0 + x, y0 + y)] });
    }
  const double cell_var = g.resolution_m * g.resolution_m / 12.0;  // uniform over a cell
  for (DetectedObject& o : objects)
  {
    Eigen::Vector2d sum = Eigen::Vector2d::Zero();
    Eigen::Matrix2d sq = Eigen::Matrix2d::Zero();
    double mass = 0.0;
    for (const FootprintCell& c : o.cells)
    {
      const Eigen::Vector2d q(g.centreX(c.x), g.centreY(c.y));
      sum += c.probability * q;
      sq += c.probability * q * q.transpose();
      mass += c.probability;
    }
    o.mass = mass;
    o.centroid_m = sum / mass;
    o.covariance_m2 = sq / mass - o.centroid_m * o.centroid_m.transpose();
    o.covariance_m2 += cell_var * Eigen::Matrix2d::Identity();
  }
  return objects;
}

}  // namespace v2x_perception
