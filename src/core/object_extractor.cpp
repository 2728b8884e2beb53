#include "v2x_perception/core/object_extractor.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

// Eigen
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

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
  if (!(object_radius_m >= 0.0 && object_radius_m <= 5.0))
    return "object_radius_m must lie in [0, 5]";
  if (!(max_fit_extent >= 1.0 && std::isfinite(max_fit_extent)))
    return "max_fit_extent must be >= 1";
  if (min_fit_cells < 3)
    return "min_fit_cells must be >= 3";
  if (!(max_fit_rms_m > 0.0 && std::isfinite(max_fit_rms_m)))
    return "max_fit_rms_m must be > 0";
  return "";
}

namespace
{
/*! Weighted centre, spread (with a cell's own extent) and mass of `o`'s cells. */
void moments(const GridGeometry& g, DetectedObject& o)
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
  o.covariance_m2 += g.resolution_m * g.resolution_m / 12.0 * Eigen::Matrix2d::Identity();  // uniform over a cell
}

/*! Weighted least squares of |q - c| - r over the cells, Gauss-Newton from `c`; returns the
 * cost (infinite if the centre runs off: no disc of radius r fits). */
double fitDisc(const GridGeometry& g, const std::vector<FootprintCell>& cells, double r, double max_shift_m,
               Eigen::Vector2d& c)
{
  const Eigen::Vector2d start = c;
  for (int it = 0; it < 20; ++it)
  {
    Eigen::Matrix2d jtj = 1e-9 * Eigen::Matrix2d::Identity();
    Eigen::Vector2d jtr = Eigen::Vector2d::Zero();
    for (const FootprintCell& cell : cells)
    {
      const Eigen::Vector2d d(g.centreX(cell.x) - c.x(), g.centreY(cell.y) - c.y());
      const double n = d.norm();
      if (n < 1e-9)
        continue;
      const Eigen::Vector2d u = d / n;
      jtj += cell.probability * u * u.transpose();
      jtr += cell.probability * (n - r) * u;
    }
    const Eigen::Vector2d step = jtj.ldlt().solve(jtr);
    c += step;
    if ((c - start).norm() > max_shift_m || !c.allFinite())
      return std::numeric_limits<double>::infinity();
    if (step.norm() < 1e-5)
      break;
  }
  double cost = 0.0;
  for (const FootprintCell& cell : cells)
  {
    const double e = std::hypot(g.centreX(cell.x) - c.x(), g.centreY(cell.y) - c.y()) - r;
    cost += cell.probability * e * e;
  }
  return cost;
}
}  // namespace

bool ObjectExtractor::complete(const GridGeometry& g, DetectedObject& o, const Eigen::Vector2d* sensor) const
{
  const double r = params_.object_radius_m;
  o.completed = false;
  o.footprint = o.cells;
  if (r <= 0.0)
    return false;
  const Eigen::Vector2d m = o.centroid_m;
  for (const FootprintCell& c : o.cells)
    if (std::hypot(g.centreX(c.x) - m.x(), g.centreY(c.y) - m.y()) > params_.max_fit_extent * r)
      return false;  // larger than one round object
  const bool enough = static_cast<int>(o.cells.size()) >= params_.min_fit_cells;
  // A fit is a disc if its cells lie on the circle (weighted RMS within max_fit_rms_m).
  auto onCircle = [&](double cost) { return std::isfinite(cost) && std::sqrt(cost / o.mass) <= params_.max_fit_rms_m; };
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(o.covariance_m2);  // column 0: the thin axis
  Eigen::Vector2d best;
  if (sensor && (m - *sensor).norm() > r)
  {
    // The hidden half lies away from the sensor: the fit from there, kept if it is a circle on
    // that side (a whole disc seen: about its centroid). Otherwise the cells stay as seen, but
    // the centre of a thin cluster (std across it < 0.4 r: a surface) is put 2 r / pi behind
    // them (a half circle's centroid): an estimate that jumps by that much between a fitted and
    // an unfitted update would split one track in two.
    const Eigen::Vector2d away = (m - *sensor).normalized();
    const Eigen::Vector2d behind = m + (2.0 * r / M_PI) * away;
    best = behind;
    const double cost = enough ? fitDisc(g, o.cells, r, 2.0 * r, best) : std::numeric_limits<double>::infinity();
    if (!onCircle(cost) || (best - m).dot(away) < -g.resolution_m)
    {
      // A half circle's arc: std 0.31 r across it; a filled disc (whose centre is its own): 0.5 r.
      if (eig.eigenvalues()(0) < 0.16 * r * r)
        o.centroid_m = behind;
      return false;
    }
  }
  else
  {
    if (!enough)
      return false;
    // From both sides of the arc along its thin axis, 2 r / pi off (a half circle's centroid).
    const Eigen::Vector2d n = eig.eigenvectors().col(0);
    Eigen::Vector2d fits[2];
    double costs[2];
    for (int k = 0; k < 2; ++k)
    {
      fits[k] = m + (k ? -1.0 : 1.0) * (2.0 * r / M_PI) * n;
      costs[k] = fitDisc(g, o.cells, r, 2.0 * r, fits[k]);
    }
    const int k = costs[1] < costs[0] ? 1 : 0;
    best = fits[k];
    // A disc, and on one side only: both fits clearly apart unless they found the same centre
    // (a whole disc seen).
    if (!onCircle(costs[k]) || ((fits[0] - fits[1]).norm() > 0.5 * r && !(costs[k] < 0.5 * costs[1 - k])))
      return false;
  }
  o.centroid_m = best;
  o.completed = true;
  // The disc's cells, at the cells' mean probability (at least the centre's cell).
  const float p = static_cast<float>(o.mass / static_cast<double>(o.cells.size()));
  o.footprint.clear();
  // Cells may lie outside the grid (the predictor clips).
  const CellIndex lo = g.cellOf(best.x() - r, best.y() - r), hi = g.cellOf(best.x() + r, best.y() + r);
  for (int y = lo.y; y <= hi.y; ++y)
    for (int x = lo.x; x <= hi.x; ++x)
      if (std::hypot(g.centreX(x) - best.x(), g.centreY(y) - best.y()) <= r)
        o.footprint.push_back({ x, y, p });
  if (o.footprint.empty())
  {
    const CellIndex c = g.cellOf(best.x(), best.y());
    o.footprint.push_back({ c.x, c.y, p });
  }
  return true;
}

ObjectExtractor::ObjectExtractor(const ObjectExtractorParams& params) : params_(params)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("ObjectExtractor: " + err);
}

std::vector<DetectedObject> ObjectExtractor::extract(const GridGeometry& g, const std::vector<float>& p,
                                                     const Eigen::Vector2d* sensor_m) const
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
  for (DetectedObject& o : objects)
  {
    moments(g, o);
    complete(g, o, sensor_m);
  }
  // One pedestrian's arc broken by a gap gives two completed clusters with nearly one centre, or
  // a completed one and a piece too small to complete on its rim: merged (cells joined, fitted
  // again) until none is left.
  const double r = params_.object_radius_m;
  auto sameObject = [&](const DetectedObject& a, const DetectedObject& b) {
    if (!a.completed)
      return false;
    if (b.completed)
      return (a.centroid_m - b.centroid_m).norm() < r;
    if ((a.centroid_m - b.centroid_m).norm() >= r + g.resolution_m)
      return false;
    for (const FootprintCell& c : b.cells)  // a piece of a's rim, not a larger object
      if (std::hypot(g.centreX(c.x) - a.centroid_m.x(), g.centreY(c.y) - a.centroid_m.y()) > params_.max_fit_extent * r)
        return false;
    return true;
  };
  for (bool merged = true; merged;)
  {
    merged = false;
    for (size_t a = 0; a < objects.size() && !merged; ++a)
      for (size_t b = 0; b < objects.size() && !merged; ++b)
        if (a != b && sameObject(objects[a], objects[b]))
        {
          if (b < a)
            std::swap(objects[a], objects[b]);  // the merged object keeps the earlier slot
          const size_t keep = std::min(a, b), drop = std::max(a, b);
          objects[keep].cells.insert(objects[keep].cells.end(), objects[drop].cells.begin(),
                                     objects[drop].cells.end());
          objects.erase(objects.begin() + static_cast<std::ptrdiff_t>(drop));
          moments(g, objects[keep]);
          complete(g, objects[keep], sensor_m);
          merged = true;
        }
  }
  return objects;
}

}  // namespace v2x_perception
