#include "v2x_perception/core/occupancy_predictor.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace v2x_perception
{
namespace
{
bool finite(double v) { return std::isfinite(v); }

//! Sampled Gaussian of standard deviation sigma [cells] about `centre` (fraction of a cell,
//! 0 = on sample 0), cut at radius_sigmas and normalised to 1 over that support. Samples below
//! cut_ratio times the peak are then dropped (not renormalised: values are never inflated).
//! k[i] is the weight of offset i - radius.
void gaussianKernel(double sigma, double radius_sigmas, double cut_ratio, std::vector<float>& k, int& radius,
                    double centre = 0.0)
{
  if (!(sigma > 1e-3))
  {
    radius = 0;
    k.assign(1, 1.0f);
    return;
  }
  const int full = static_cast<int>(std::ceil(radius_sigmas * sigma + std::abs(centre)));
  radius = full;
  if (cut_ratio > 0.0 && cut_ratio < 1.0)
    radius = std::min(full, static_cast<int>(std::ceil(sigma * std::sqrt(2.0 * std::log(1.0 / cut_ratio)) +
                                                         std::abs(centre))));
  double sum = 0.0;
  for (int i = -full; i <= full; ++i)
    sum += std::exp(-0.5 * (i - centre) * (i - centre) / (sigma * sigma));
  k.resize(2 * radius + 1);
  for (int i = -radius; i <= radius; ++i)
    k[i + radius] = static_cast<float>(std::exp(-0.5 * (i - centre) * (i - centre) / (sigma * sigma)) / sum);
}

struct Clip
{
  int x0, y0, x1, y1;  // window cells (half-open) that lie in the grid
};

Clip clipLayer(const ObjectLayer& l, const GridGeometry& g)
{
  return { std::max(0, -l.x0), std::max(0, -l.y0), std::min(l.width, g.width - l.x0),
           std::min(l.height, g.height - l.y0) };
}

//! Grid index of window cell (0, y), signed: the window may start left of the grid.
std::ptrdiff_t rowStart(const ObjectLayer& l, int y, const GridGeometry& g)
{
  return static_cast<std::ptrdiff_t>(l.y0 + y) * g.width + l.x0;
}
}  // namespace

std::string OccupancyPredictorParams::validate() const
{
  if (!(horizon_step_s > 0.0 && finite(horizon_step_s)))
    return "horizon_step_s must be > 0";
  if (!(horizon_max_s >= 0.0 && finite(horizon_max_s)))
    return "horizon_max_s must be >= 0";
  if (horizon_max_s / horizon_step_s > 1000.0)
    return "horizon_max_s / horizon_step_s must be <= 1000 horizons";
  if (!(prediction_acceleration_psd_m2ps3 >= 0.0 && finite(prediction_acceleration_psd_m2ps3)))
    return "prediction_acceleration_psd_m2ps3 must be >= 0";
  if (!(min_speed_mps >= 0.0 && finite(min_speed_mps)))
    return "min_speed_mps must be >= 0";
  if (!(standing_speed_sigmas >= 0.0 && finite(standing_speed_sigmas)))
    return "standing_speed_sigmas must be >= 0";
  if (!(paper_speed_mps >= 0.0 && finite(paper_speed_mps)))
    return "paper_speed_mps must be >= 0";
  if (!finite(paper_heading_rad))
    return "paper_heading_rad must be finite";
  if (!(paper_spread_growth_mps >= 0.0 && finite(paper_spread_growth_mps)))
    return "paper_spread_growth_mps must be >= 0";
  if (!(kernel_radius_sigmas >= 1.0 && kernel_radius_sigmas <= 10.0))
    return "kernel_radius_sigmas must lie in [1, 10]";
  if (!(min_cell_probability >= 0.0 && min_cell_probability < ProbabilityBands::kLowerEdge))
    return "min_cell_probability must lie in [0, 0.1)";
  if (mode != PredictionMode::kTracked && mode != PredictionMode::kPaperExact)
    return "mode must be tracked or paper_exact";
  return "";
}

std::vector<double> OccupancyPredictorParams::horizons() const
{
  std::vector<double> h;
  for (int k = 0; k * horizon_step_s <= horizon_max_s + 1e-9; ++k)
    h.push_back(k * horizon_step_s);
  return h;
}

double ObjectLayer::mass() const
{
  double m = 0.0;
  for (float p : probabilities)
    m += p;
  return m;
}

Eigen::Vector2d ObjectLayer::meanCell() const
{
  Eigen::Vector2d s = Eigen::Vector2d::Zero();
  double m = 0.0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
    {
      const double p = probabilities[static_cast<size_t>(y) * width + x];
      s += p * Eigen::Vector2d(x0 + x + 0.5, y0 + y + 0.5);
      m += p;
    }
  return m > 0.0 ? Eigen::Vector2d(s / m) : s;
}

Eigen::Matrix2d ObjectLayer::covarianceCells() const
{
  const Eigen::Vector2d mu = meanCell();
  Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
  double m = 0.0;
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
    {
      const double p = probabilities[static_cast<size_t>(y) * width + x];
      const Eigen::Vector2d d = Eigen::Vector2d(x0 + x + 0.5, y0 + y + 0.5) - mu;
      c += p * d * d.transpose();
      m += p;
    }
  return m > 0.0 ? Eigen::Matrix2d(c / m) : c;
}

OccupancyPredictor::OccupancyPredictor(const GridGeometry& geometry, const OccupancyPredictorParams& params)
  : geometry_(geometry), params_(params), bands_(params.free_as_unknown)
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("OccupancyPredictor: " + err);
  if (!geometry_.valid())
    throw std::invalid_argument("OccupancyPredictor: invalid grid geometry");
  horizons_ = params_.horizons();
}

Eigen::Vector2d OccupancyPredictor::effectiveVelocity(const PredictionObject& o) const
{
  if (params_.mode == PredictionMode::kPaperExact)
    return params_.paper_speed_mps * Eigen::Vector2d(std::cos(params_.paper_heading_rad),
                                                     std::sin(params_.paper_heading_rad));
  const double speed = o.velocity_mps.norm();
  if (!(speed > params_.min_speed_mps))
    return Eigen::Vector2d::Zero();
  const Eigen::Vector2d dir = o.velocity_mps / speed;
  const double speed_std = std::sqrt(std::max(0.0, dir.dot(o.velocity_covariance_m2ps2 * dir)));
  if (speed < params_.standing_speed_sigmas * speed_std)
    return Eigen::Vector2d::Zero();
  return o.velocity_mps;
}

Eigen::Matrix2d OccupancyPredictor::spreadCovarianceCells(const PredictionObject& o, double t) const
{
  const double r2 = geometry_.resolution_m * geometry_.resolution_m;
  if (params_.mode == PredictionMode::kPaperExact)
  {
    const double s = params_.paper_spread_growth_mps * t;
    return (s * s / r2) * Eigen::Matrix2d::Identity();
  }
  return (o.velocity_covariance_m2ps2 * t * t +
          params_.prediction_acceleration_psd_m2ps3 * t * t * t / 3.0 * Eigen::Matrix2d::Identity()) /
         r2;
}

ObjectLayer OccupancyPredictor::predictObject(const PredictionObject& object, double t_s) const
{
  ObjectLayer out;
  std::vector<float> scratch;
  predictInto(object, t_s, 0.0f, out, scratch);
  return out;
}

void OccupancyPredictor::predictInto(const PredictionObject& o, double t, float min_keep, ObjectLayer& out,
                                     std::vector<float>& scratch) const
{
  out.probabilities.clear();
  out.width = out.height = 0;
  if (o.cells.empty())
    return;
  int fx0 = std::numeric_limits<int>::max(), fy0 = fx0, fx1 = std::numeric_limits<int>::min(), fy1 = fx1;
  for (const FootprintCell& c : o.cells)
  {
    fx0 = std::min(fx0, c.x);
    fx1 = std::max(fx1, c.x);
    fy0 = std::min(fy0, c.y);
    fy1 = std::max(fy1, c.y);
  }
  const Eigen::Vector2d shift = (o.offset_m + effectiveVelocity(o) * t) / geometry_.resolution_m;
  const double ix = std::floor(shift.x()), iy = std::floor(shift.y());
  const float ax = static_cast<float>(shift.x() - ix), ay = static_cast<float>(shift.y() - iy);

  const Eigen::Matrix2d cov = spreadCovarianceCells(o, t);
  const double sx = std::sqrt(std::max(0.0, cov(0, 0))), sy = std::sqrt(std::max(0.0, cov(1, 1)));
  // Moments of the footprint [cells] (cell centres at +0.5).
  double mass = 0.0, mx = 0.0, my = 0.0, vx = 0.0, vy = 0.0;
  float max_p = 0.0f;
  for (const FootprintCell& c : o.cells)
  {
    mass += c.probability;
    mx += c.probability * (c.x + 0.5);
    my += c.probability * (c.y + 0.5);
    max_p = std::max(max_p, c.probability);
  }
  if (!(mass > 0.0))
    return;
  mx /= mass;
  my /= mass;
  for (const FootprintCell& c : o.cells)
  {
    vx += c.probability * (c.x + 0.5 - mx) * (c.x + 0.5 - mx);
    vy += c.probability * (c.y + 0.5 - my) * (c.y + 0.5 - my);
  }
  vx = vx / mass + 1.0 / 12.0;
  vy = vy / mass + 1.0 / 12.0;
  std::vector<float> kx, ky;
  int rx = 0, ry = 0;

  // Wide spread (kernel at least twice the footprint's extent): the footprint is replaced by its
  // mass at its mean with its covariance added (moment matching): the result is an outer product
  // of two 1D Gaussians, one multiplication per cell instead of a full 2D pass.
  if (sx >= 2.0 * std::sqrt(vx) && sy >= 2.0 * std::sqrt(vy))
  {
    const double gx = std::sqrt(sx * sx + vx), gy = std::sqrt(sy * sy + vy);
    const double peak = mass / (2.0 * M_PI * gx * gy);
    if (min_keep > 0.0f && peak < min_keep)
      return;  // nothing of it would reach the banded layers
    const double cut = min_keep > 0.0f ? min_keep / peak : 0.0;
    const double cx = mx + shift.x() - 0.5, cy = my + shift.y() - 0.5;  // continuous cell index of the mean
    const double fx = std::floor(cx), fy = std::floor(cy);
    gaussianKernel(gx, params_.kernel_radius_sigmas, cut, kx, rx, cx - fx);
    gaussianKernel(gy, params_.kernel_radius_sigmas, cut, ky, ry, cy - fy);
    out.x0 = static_cast<int>(fx) - rx;
    out.y0 = static_cast<int>(fy) - ry;
    out.width = 2 * rx + 1;
    out.height = 2 * ry + 1;
    out.probabilities.resize(static_cast<size_t>(out.width) * out.height);
    for (int y = 0; y < out.height; ++y)
    {
      const float wy = static_cast<float>(mass) * ky[y];
      float* dst = out.probabilities.data() + static_cast<size_t>(y) * out.width;
      for (int x = 0; x < out.width; ++x)
        dst[x] = wy * kx[x];
    }
    return;
  }

  // 1. Bilinear splat of the shifted footprint: mass and mean exact, one extra row and column.
  const int ws = fx1 - fx0 + 2, hs = fy1 - fy0 + 2;
  {
    const double k0x = sx > 1e-3 ? 1.0 / (std::sqrt(2.0 * M_PI) * sx) : 1.0;
    const double k0y = sy > 1e-3 ? 1.0 / (std::sqrt(2.0 * M_PI) * sy) : 1.0;
    const double peak = std::min<double>(max_p, mass * std::min(1.0, k0x) * std::min(1.0, k0y));
    const double cut = min_keep > 0.0f && peak > 0.0 ? min_keep / peak : 0.0;
    gaussianKernel(sx, params_.kernel_radius_sigmas, cut, kx, rx);
    gaussianKernel(sy, params_.kernel_radius_sigmas, cut, ky, ry);
  }
  const int w = ws + 2 * rx, h = hs + 2 * ry;
  scratch.assign(static_cast<size_t>(ws) * hs + static_cast<size_t>(w) * hs, 0.0f);
  float* splat = scratch.data();
  float* rows = splat + static_cast<size_t>(ws) * hs;
  for (const FootprintCell& c : o.cells)
  {
    float* s = splat + static_cast<size_t>(c.y - fy0) * ws + (c.x - fx0);
    s[0] += c.probability * (1.0f - ax) * (1.0f - ay);
    s[1] += c.probability * ax * (1.0f - ay);
    s[ws] += c.probability * (1.0f - ax) * ay;
    s[ws + 1] += c.probability * ax * ay;
  }
  // 2. Row pass, scattered from the non-zero splat cells only.
  for (int y = 0; y < hs; ++y)
    for (int x = 0; x < ws; ++x)
    {
      const float v = splat[static_cast<size_t>(y) * ws + x];
      if (v == 0.0f)
        continue;
      float* dst = rows + static_cast<size_t>(y) * w + x;
      for (int k = 0; k <= 2 * rx; ++k)
        dst[k] += v * kx[k];
    }
  // 3. Column pass: whole rows at a time (contiguous, vectorised).
  out.x0 = fx0 + static_cast<int>(ix) - rx;
  out.y0 = fy0 + static_cast<int>(iy) - ry;
  out.width = w;
  out.height = h;
  out.probabilities.assign(static_cast<size_t>(w) * h, 0.0f);
  for (int y = 0; y < hs; ++y)
  {
    const float* src = rows + static_cast<size_t>(y) * w;
    for (int k = 0; k <= 2 * ry; ++k)
    {
      float* dst = out.probabilities.data() + static_cast<size_t>(y + k) * w;
      const float g = ky[k];
      for (int x = 0; x < w; ++x)
        dst[x] += g * src[x];
    }
  }
}

std::string OccupancyPredictor::predict(const std::vector<float>& static_probabilities,
                                        const std::vector<PredictionObject>& objects,
                                        std::vector<std::vector<int8_t>>& bands)
{
  const size_t n = geometry_.size();
  if (static_probabilities.size() != n)
  {
    bands.clear();
    std::ostringstream err;
    err << "static layer has " << static_probabilities.size() << " cells, the grid " << n;
    return err.str();
  }
  static_bands_.resize(n);
  for (size_t i = 0; i < n; ++i)
    static_bands_[i] = bands_.quantize(static_probabilities[i]);
  if (not_dynamic_.size() != n)
    not_dynamic_.assign(n, 1.0f);
  bands.resize(horizons_.size());
  layers_.resize(objects.size());
  const float min_p = static_cast<float>(params_.min_cell_probability);
  const GridGeometry& g = geometry_;
  for (size_t k = 0; k < horizons_.size(); ++k)
  {
    std::vector<int8_t>& out = bands[k];
    out = static_bands_;
    for (size_t o = 0; o < objects.size(); ++o)
      predictInto(objects[o], horizons_[k], min_p, layers_[o], scratch_);
    // Probabilistic OR of the objects, then with the static layer, only where objects are.
    for (const ObjectLayer& l : layers_)
    {
      const Clip c = clipLayer(l, g);
      for (int y = c.y0; y < c.y1; ++y)
      {
        const float* src = l.probabilities.data() + static_cast<size_t>(y) * l.width;
        const std::ptrdiff_t row = rowStart(l, y, g);
        for (int x = c.x0; x < c.x1; ++x)
          if (src[x] >= min_p)
            not_dynamic_[row + x] *= 1.0f - std::min(src[x], 1.0f);
      }
    }
    for (const ObjectLayer& l : layers_)
    {
      const Clip c = clipLayer(l, g);
      for (int y = c.y0; y < c.y1; ++y)
      {
        const std::ptrdiff_t row = rowStart(l, y, g);
        for (int x = c.x0; x < c.x1; ++x)
        {
          const float nd = not_dynamic_[row + x];
          if (nd == 1.0f)
            continue;
          const float ps = static_probabilities[row + x];
          const float pd = 1.0f - nd;
          // Unknown static: the cell is known occupied only if the objects make it so.
          const float total = std::isnan(ps) ? (pd >= ProbabilityBands::kLowerEdge ?
                                                    pd :
                                                    std::numeric_limits<float>::quiet_NaN()) :
                                               1.0f - (1.0f - ps) * nd;
          out[row + x] = bands_.quantize(total);
        }
      }
    }
    for (const ObjectLayer& l : layers_)
    {
      const Clip c = clipLayer(l, g);
      for (int y = c.y0; y < c.y1; ++y)
        std::fill_n(not_dynamic_.begin() + (rowStart(l, y, g) + c.x0), c.x1 - c.x0, 1.0f);
    }
  }
  return "";
}

}  // namespace v2x_perception
