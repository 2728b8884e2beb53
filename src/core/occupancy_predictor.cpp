#include "v2x_perception/core/occupancy_predictor.hpp"

// STL
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>
#include <sstream>
#include <stdexcept>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

// v2x_perception
#include "v2x_perception/core/covariance_2d.hpp"

namespace v2x_perception
{
namespace
{
#include "prediction_simd.inc"
#include "gaussian_window.inc"

//! Eigenvalues of a symmetric 2x2 clamped at 0 (covariances from outside may be slightly indefinite).
Eigen::Matrix2d clampPsd(const Eigen::Matrix2d& m)
{
  const double a = m(0, 0), d = m(1, 1), b = 0.5 * (m(0, 1) + m(1, 0));
  const double mean = 0.5 * (a + d), dev = std::sqrt(0.25 * (a - d) * (a - d) + b * b);
  if (mean - dev >= 0.0)
    return (Eigen::Matrix2d() << a, b, b, d).finished();
  const double l1 = std::max(0.0, mean + dev);
  Eigen::Vector2d v = std::abs(b) > 1e-300 ? Eigen::Vector2d(l1 - d, b) : (a >= d ? Eigen::Vector2d(1, 0) :
                                                                                   Eigen::Vector2d(0, 1));
  v.normalize();
  return l1 * v * v.transpose();
}

bool psd(const Eigen::Matrix2d& m)
{
  return m(0, 0) >= 0.0 && m(1, 1) >= 0.0 && m(0, 0) * m(1, 1) - m(0, 1) * m(1, 0) >= 0.0;
}

//! Footprint moments [cells]: mass, mean (cell centres at +0.5), covariance (+ 1/12 per cell).
struct Footprint
{
  double mass = 0.0;
  Eigen::Vector2d mean = Eigen::Vector2d::Zero();
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  float max_p = 0.0f;

  bool init(const std::vector<FootprintCell>& cells)
  {
    if (cells.empty())
      return false;
    x0 = y0 = std::numeric_limits<int>::max();
    x1 = y1 = std::numeric_limits<int>::min();
    mass = 0.0;
    mean.setZero();
    max_p = 0.0f;
    for (const FootprintCell& c : cells)
    {
      x0 = std::min(x0, c.x);
      x1 = std::max(x1, c.x);
      y0 = std::min(y0, c.y);
      y1 = std::max(y1, c.y);
      mass += c.probability;
      mean += c.probability * Eigen::Vector2d(c.x + 0.5, c.y + 0.5);
      max_p = std::max(max_p, c.probability);
    }
    if (!(mass > 0.0))
      return false;
    mean /= mass;
    cov.setZero();
    for (const FootprintCell& c : cells)
    {
      const Eigen::Vector2d d = Eigen::Vector2d(c.x + 0.5, c.y + 0.5) - mean;
      cov += c.probability * d * d.transpose();
    }
    cov = cov / mass + Eigen::Matrix2d::Identity() / 12.0;
    return true;
  }
};
//! A run of equal footprint values: cells [x, x + n) of footprint row y.
struct Run
{
  int x, y, n;
  float v;
};

//! Scratch of planObject().
struct PlanScratch
{
  std::vector<float> splat, footprint, prefix;
  ObjectLayer kernel;
  std::vector<RowSpan> kernel_spans;
  std::vector<Run> runs;
};

//! At most this share of an object's mass is put back onto its free cells (the rest, where it is
//! nearly all blocked, is dropped: the static layer shows the obstacle anyway).
constexpr double kMaxBlockedShare = 0.8;

/*! Static obstacles in grid row y within columns [x0, x0 + n): their columns, ascending. */
struct BlockedRun
{
  const int *first, *last;
  bool empty() const { return first == last; }
};
BlockedRun blockedColumns(const std::vector<int>& row_start, const std::vector<int>& xs, int y, int x0, int n)
{
  const int* row_first = xs.data() + row_start[static_cast<size_t>(y)];
  const int* row_last = xs.data() + row_start[static_cast<size_t>(y) + 1];
  const int* first = std::lower_bound(row_first, row_last, x0);
  return { first, std::lower_bound(first, row_last, x0 + n) };
}

}  // namespace

/*! Per-object plans and scratch, reused across horizons and calls (no allocation in steady state). */
struct OccupancyPredictor::Workspace
{
  struct Item
  {
    bool active = false;       //!< something of it lies in the grid at this horizon
    bool overlaps = false;     //!< its box meets another active item's
    bool dense = false;        //!< narrow regime: `layer`; else the Gaussian `g` on `spans`
    int bx0 = 0, by0 = 0, bx1 = -1, by1 = -1;  //!< box in the grid (inclusive)
    ObjectLayer layer;
    ShearedGaussian g;
    std::vector<RowSpan> spans;
    //! Its mass on static obstacles goes to its other cells: theirs are multiplied by this.
    float redistribute = 1.0f;
    size_t object = 0;    //!< index of its object
    float weight = 1.0f;  //!< of its hypothesis (a stop-and-go object has two), in its plan's mass
  };
  std::vector<Item> items;  //!< one per object and hypothesis
  std::vector<float> ns;   //!< 1 - P_s per cell, -1 where unknown (+ kBlock padding)
  std::vector<float> nd;   //!< product of (1 - p) of overlapping objects, 1 elsewhere (+ padding)
  std::vector<float> row;  //!< one generated row (+ padding)
  std::vector<int8_t> static_bands;
  std::vector<float> last_static;  //!< the static input the above were computed from
  //! Static obstacles (P_s >= blocked_static_probability), row by row: the columns of row y are
  //! blocked_x[blocked_row[y] .. blocked_row[y + 1]), ascending.
  std::vector<int> blocked_row, blocked_x;
  std::unique_ptr<PlanScratch> plan = std::make_unique<PlanScratch>();
};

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
  if (!(blocked_static_probability >= 0.0 && blocked_static_probability <= 1.0))
    return "blocked_static_probability must be in [0, 1]";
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
  for (size_t i = 0; i < static_cast<size_t>(width) * height; ++i)
    m += probabilities[i];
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
  : geometry_(geometry), params_(params), bands_(params.free_as_unknown), ws_(std::make_unique<Workspace>())
{
  const std::string err = params_.validate();
  if (!err.empty())
    throw std::invalid_argument("OccupancyPredictor: " + err);
  if (!geometry_.valid())
    throw std::invalid_argument("OccupancyPredictor: invalid grid geometry");
  horizons_ = params_.horizons();
}

OccupancyPredictor::~OccupancyPredictor() = default;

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

WalkingTime walkingTime(double stop_rate_hz, double start_rate_hz, bool walking_now, double t)
{
  // P(walking at s) = pi + a e^(-k s), k = stop + start rate, pi = start / k, a = p0 - pi; the
  // second moment is 2 int_0^t P(walking at s) int_s^t P(walking at u | walking at s) du ds.
  WalkingTime w;
  const double p0 = walking_now ? 1.0 : 0.0;
  const double k = stop_rate_hz + start_rate_hz;
  if (!(k * t > 1e-6))
  {
    w.mean_s = p0 * t;
    return w;
  }
  const double pi = start_rate_hz / k, a = p0 - pi, b = 1.0 - pi, e = std::exp(-k * t);
  w.mean_s = pi * t + a * (1.0 - e) / k;
  const double i1 = pi * pi * t * t / 2.0;
  const double i2 = pi * b / k * (t - (1.0 - e) / k);
  const double i3 = a * pi * (k * t - 1.0 + e) / (k * k);
  const double i4 = a * b / k * ((1.0 - e) / k - t * e);
  w.variance_s2 = std::max(0.0, 2.0 * (i1 + i2 + i3 + i4) - w.mean_s * w.mean_s);
  return w;
}

int OccupancyPredictor::motionComponents(const PredictionObject& o, double t, MotionComponent out[2]) const
{
  if (params_.mode == PredictionMode::kPaperExact)
  {
    const double s = params_.paper_spread_growth_mps * t;
    out[0].weight = 1.0;
    out[0].shift_m = o.offset_m + effectiveVelocity(o) * t;
    out[0].covariance_m2 = s * s * Eigen::Matrix2d::Identity();
    return 1;
  }
  // The track's terms grow with the time it moves (tm), the white acceleration with t.
  const Eigen::Matrix2d& pv = o.position_velocity_covariance_m2ps;
  auto track = [&](double tm) {
    return Eigen::Matrix2d(o.position_covariance_m2 + tm * (pv + pv.transpose()) + tm * tm * o.velocity_covariance_m2ps2 +
                           params_.prediction_acceleration_psd_m2ps3 * t * t * t / 3.0 * Eigen::Matrix2d::Identity());
  };
  if (!(o.stop_rate_hz > 0.0))
  {
    out[0].weight = 1.0;
    out[0].shift_m = o.offset_m + effectiveVelocity(o) * t;
    out[0].covariance_m2 = track(t);
    return 1;
  }
  // Stop-and-go: no event by t (it walks on, or stands on), else the walking time given one.
  const double rate = o.walking_now ? o.stop_rate_hz : o.start_rate_hz;
  const double q = std::exp(-rate * t), tq = o.walking_now ? t : 0.0;
  const WalkingTime w = walkingTime(o.stop_rate_hz, o.start_rate_hz, o.walking_now, t);
  int n = 0;
  if (q > 1e-9)
  {
    out[n].weight = q;
    out[n].shift_m = o.offset_m + o.walk_velocity_mps * tq;
    out[n].covariance_m2 = track(tq);
    ++n;
  }
  if (1.0 - q > 1e-9)
  {
    const double mean = (w.mean_s - q * tq) / (1.0 - q);
    const double second = (w.variance_s2 + w.mean_s * w.mean_s - q * tq * tq) / (1.0 - q);
    out[n].weight = 1.0 - q;
    out[n].shift_m = o.offset_m + o.walk_velocity_mps * mean;
    out[n].covariance_m2 = track(mean) + std::max(0.0, second - mean * mean) * o.walk_velocity_mps *
                                             o.walk_velocity_mps.transpose();
    ++n;
  }
  return n;
}

Eigen::Vector2d OccupancyPredictor::meanShift(const PredictionObject& o, double t) const
{
  MotionComponent c[2];
  const int n = motionComponents(o, t, c);
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i)
    m += c[i].weight * c[i].shift_m;
  return m;
}

Eigen::Matrix2d OccupancyPredictor::spreadCovarianceCells(const PredictionObject& o, double t) const
{
  MotionComponent c[2];
  const int n = motionComponents(o, t, c);
  Eigen::Vector2d m = Eigen::Vector2d::Zero();
  for (int i = 0; i < n; ++i)
    m += c[i].weight * c[i].shift_m;
  Eigen::Matrix2d cov = Eigen::Matrix2d::Zero();
  for (int i = 0; i < n; ++i)
    cov += c[i].weight * (c[i].covariance_m2 + (c[i].shift_m - m) * (c[i].shift_m - m).transpose());
  return clampPsd(cov / (geometry_.resolution_m * geometry_.resolution_m));
}

namespace
{
/*!
 * Plan of one object at one horizon. Wide spread: the moment-matched Gaussian (returns true, g
 * set). Narrow spread: the footprint splatted at its shifted position, convolved with the
 * cell-centred kernel (returns false, `layer` set, pad floats allocated after it).
 */
bool planObject(const PredictionObject& o, const Footprint& f, const Eigen::Vector2d& shift, const Eigen::Matrix2d& cov,
                double weight, double radius_sigmas, ShearedGaussian& g, ObjectLayer& layer, PlanScratch& scratch,
                size_t pad)
{
  std::vector<float>& splat = scratch.splat;
  ObjectLayer& kernel = scratch.kernel;
  std::vector<RowSpan>& kernel_spans = scratch.kernel_spans;
  const Eigen::Matrix2d total = cov + f.cov;
  const double syy = total(1, 1), sxx_cond = total(0, 0) - total(0, 1) * total(0, 1) / std::max(syy, 1e-300);
  // Moment-matched once the spread is twice the footprint's width in every direction, or five
  // times it in one (a stop-and-go walker spread along its path: a dense kernel over that
  // elongated box would cost more than everything else).
  const bool elongated = largestEigenvalue(cov) >= 25.0 * largestEigenvalue(f.cov);
  if ((psd(cov - 4.0 * f.cov) || elongated) && syy >= 0.64 && sxx_cond >= 0.64)
  {
    g.init(weight * f.mass, f.mean.x() + shift.x() - 0.5, f.mean.y() + shift.y() - 0.5, total, radius_sigmas);
    return true;
  }
  // The kernel: mass 1, centred on a cell (symmetric, so the footprint's mean is kept exactly);
  // the sub-cell part of the shift is a bilinear splat (mass and mean exact).
  ShearedGaussian k;
  k.init(weight, 0.0, 0.0, cov, radius_sigmas);
  const double ix = std::floor(shift.x()), iy = std::floor(shift.y());
  const float ax = static_cast<float>(shift.x() - ix), ay = static_cast<float>(shift.y() - iy);
  const float w00 = (1.0f - ax) * (1.0f - ay), w10 = ax * (1.0f - ay), w01 = (1.0f - ax) * ay, w11 = ax * ay;
  if (k.shear == 0.0)
  {
    // Separable (no cross-covariance): splat, then a row pass scattered from the non-zero splat
    // cells and a column pass over whole rows. Loops run over whole lanes: kernels and rows are
    // padded with zeros to a multiple of 4 (adding 0 past a row's end changes nothing).
    const int ws = f.x1 - f.x0 + 2, hs = f.y1 - f.y0 + 2;  // splat window: one more column and row
    const int rx = k.cols.radius, ry = k.rows.radius, lx = 2 * rx + 1, ly = 2 * ry + 1;
    const int lx4 = (lx + 3) & ~3;
    std::vector<float>& kx = kernel.probabilities;  // scratch: both 1D kernels
    kx.assign(static_cast<size_t>(lx4 + ly) + 8, 0.0f);
    windowValues(k.cols, kx.data());
    std::fill(kx.begin() + lx, kx.begin() + lx4, 0.0f);
    float* ky = kx.data() + lx4;
    windowValues(k.rows, ky);
    const int w = ws + 2 * rx, h = hs + 2 * ry, w4 = (w + 3) & ~3;
    splat.assign(static_cast<size_t>(ws) * hs + static_cast<size_t>(w4) * hs + 8, 0.0f);
    float* rows = splat.data() + static_cast<size_t>(ws) * hs;
    for (const FootprintCell& c : o.cells)
    {
      float* s = splat.data() + static_cast<size_t>(c.y - f.y0) * ws + (c.x - f.x0);
      s[0] += c.probability * w00;
      s[1] += c.probability * w10;
      s[ws] += c.probability * w01;
      s[ws + 1] += c.probability * w11;
    }
    for (int y = 0; y < hs; ++y)
      for (int x = 0; x < ws; ++x)
      {
        const float v = splat[static_cast<size_t>(y) * ws + x];
        if (v == 0.0f)
          continue;
        float* dst = rows + static_cast<size_t>(y) * w4 + x;
        for (int i = 0; i < lx4; i += 4)
          store4(dst + i, load4(dst + i) + v * load4(kx.data() + i));
      }
    layer.x0 = f.x0 + static_cast<int>(ix) - rx;
    layer.y0 = f.y0 + static_cast<int>(iy) - ry;
    layer.width = w;
    layer.height = h;
    layer.probabilities.assign(static_cast<size_t>(w) * h + pad + 4, 0.0f);
    for (int y = 0; y < hs; ++y)
    {
      const float* src = rows + static_cast<size_t>(y) * w4;
      for (int j = 0; j < ly; ++j)
      {
        float* dst = layer.probabilities.data() + static_cast<size_t>(y + j) * w;
        const float g = ky[j];
        for (int x = 0; x < w; x += 4)  // past w: src is 0 there (row padding), dst gains 0
          store4(dst + x, load4(dst + x) + g * load4(src + x));
      }
    }
    layer.probabilities.resize(static_cast<size_t>(w) * h + pad);
    return false;
  }
  // General: the unshifted footprint convolved with the kernel row by row, then the bilinear
  // sub-cell shift as a 2 x 2 pass. The footprint's rows are runs of equal values (band values):
  // a run of length L convolved with a kernel row is v (C(d) - C(d - L)), C the row's prefix sum.
  denseLayer(k, kernel, kernel_spans, 0);
  const int fw = f.x1 - f.x0 + 1, fh = f.y1 - f.y0 + 1;
  std::vector<float>& dense = scratch.footprint;
  dense.assign(static_cast<size_t>(fw) * fh + 1, 0.0f);
  for (const FootprintCell& c : o.cells)
    dense[static_cast<size_t>(c.y - f.y0) * fw + (c.x - f.x0)] += c.probability;
  std::vector<Run>& runs = scratch.runs;
  runs.clear();
  int longest = 1;
  for (int y = 0; y < fh; ++y)
    for (int x = 0; x < fw;)
    {
      const float v = dense[static_cast<size_t>(y) * fw + x];
      int e = x + 1;
      while (e < fw && dense[static_cast<size_t>(y) * fw + e] == v)
        ++e;
      if (v != 0.0f)
      {
        runs.push_back({ x, y, e - x, v });
        longest = std::max(longest, e - x);
      }
      x = e;
    }
  const int tw = fw - 1 + kernel.width, th = fh - 1 + kernel.height;  // footprint (x) kernel
  const int pw = tw + 2 + 4;                                          // + a zero border, + lanes
  splat.assign(static_cast<size_t>(pw) * (th + 2) + 8, 0.0f);
  std::vector<float>& cum = scratch.prefix;
  for (const RowSpan& r : kernel_spans)
  {
    // cum[longest + d] = C(d) = sum of the row's values up to d: 0 before, the row sum after.
    const float* kv = kernel.probabilities.data() + static_cast<size_t>(r.y - kernel.y0) * kernel.width +
                      (r.x0 - kernel.x0);
    cum.assign(static_cast<size_t>(2 * longest + r.n + 8), 0.0f);
    const float sum = prefixSum(kv, r.n, cum.data() + longest);
    std::fill(cum.begin() + longest + r.n, cum.end(), sum);
    float* base = splat.data() + static_cast<size_t>(r.y - kernel.y0 + 1) * pw + (1 + r.x0 - kernel.x0);
    const float* c0 = cum.data() + longest;
    for (const Run& run : runs)
    {
      const V4f v = all4(run.v);
      float* dst = base + static_cast<size_t>(run.y) * pw + run.x;
      const float* lo = c0 - run.n;
      const int m = r.n + run.n - 1;  // lanes past m add v (sum - sum) = 0
      for (int d = 0; d < m; d += 4)
        store4(dst + d, load4(dst + d) + v * (load4(c0 + d) - load4(lo + d)));
    }
  }
  layer.x0 = f.x0 + kernel.x0 + static_cast<int>(ix);
  layer.y0 = f.y0 + kernel.y0 + static_cast<int>(iy);
  layer.width = tw + 1;
  layer.height = th + 1;
  layer.probabilities.resize(static_cast<size_t>(layer.width) * layer.height + pad + 4);
  for (int y = 0; y < layer.height; ++y)
  {
    const float* lo = splat.data() + static_cast<size_t>(y) * pw;  // padded row y - 1 of the result
    const float* hi = lo + pw;
    float* dst = layer.probabilities.data() + static_cast<size_t>(y) * layer.width;
    for (int x = 0; x < layer.width; x += 4)  // the lanes past the width are rewritten by the next row
    {
      // (prefix differences leave rounding of +-1e-8 of a row's sum in its tails: kept >= 0)
      const V4f v = w00 * load4(hi + x + 1) + w10 * load4(hi + x) + w01 * load4(lo + x + 1) + w11 * load4(lo + x);
      store4(dst + x, select4(v > 0.0f, v, all4(0.0f)));
    }
  }
  layer.probabilities.resize(static_cast<size_t>(layer.width) * layer.height + pad);
  std::fill(layer.probabilities.end() - static_cast<std::ptrdiff_t>(pad), layer.probabilities.end(), 0.0f);
  return false;
}

/*! One motion component's layer on its own window (no pad). */
ObjectLayer componentLayer(const PredictionObject& o, const Footprint& f, const Eigen::Vector2d& shift_cells,
                           const Eigen::Matrix2d& cov_cells, double radius_sigmas, PlanScratch& scratch)
{
  ObjectLayer out;
  ShearedGaussian g;
  if (planObject(o, f, shift_cells, cov_cells, 1.0, radius_sigmas, g, out, scratch, 0))
    denseLayer(g, out, scratch.kernel_spans, 0);
  out.probabilities.resize(static_cast<size_t>(out.width) * out.height);
  return out;
}

/*! The weighted sum of layers on the union of their windows, pad zeros after it. */
void weightedSum(const ObjectLayer* layers, const double* weights, int n, size_t pad, ObjectLayer& out)
{
  int x0 = std::numeric_limits<int>::max(), y0 = x0, x1 = std::numeric_limits<int>::min(), y1 = x1;
  for (int i = 0; i < n; ++i)
  {
    if (layers[i].width <= 0 || layers[i].height <= 0)
      continue;
    x0 = std::min(x0, layers[i].x0);
    y0 = std::min(y0, layers[i].y0);
    x1 = std::max(x1, layers[i].x0 + layers[i].width);
    y1 = std::max(y1, layers[i].y0 + layers[i].height);
  }
  out = ObjectLayer();
  if (x0 >= x1 || y0 >= y1)
    return;
  out.x0 = x0;
  out.y0 = y0;
  out.width = x1 - x0;
  out.height = y1 - y0;
  out.probabilities.assign(static_cast<size_t>(out.width) * out.height + pad, 0.0f);
  for (int i = 0; i < n; ++i)
  {
    const ObjectLayer& l = layers[i];
    const float w = static_cast<float>(weights[i]);
    for (int y = 0; y < l.height; ++y)
    {
      const float* src = l.probabilities.data() + static_cast<size_t>(y) * l.width;
      float* dst = out.probabilities.data() + static_cast<size_t>(y + l.y0 - y0) * out.width + (l.x0 - x0);
      for (int x = 0; x < l.width; ++x)
        dst[x] += w * src[x];
    }
  }
}
}  // namespace

ObjectLayer OccupancyPredictor::predictObject(const PredictionObject& o, double t) const
{
  ObjectLayer out;
  Footprint f;
  if (!f.init(o.cells))
    return out;
  MotionComponent c[2];
  const int n = motionComponents(o, t, c);
  ObjectLayer layers[2];
  double weights[2];
  PlanScratch scratch;
  const double r = geometry_.resolution_m;
  for (int i = 0; i < n; ++i)
  {
    layers[i] = componentLayer(o, f, c[i].shift_m / r, clampPsd(c[i].covariance_m2 / (r * r)),
                               params_.kernel_radius_sigmas, scratch);
    weights[i] = c[i].weight;
  }
  if (n == 1 && weights[0] == 1.0)
    return std::move(layers[0]);
  weightedSum(layers, weights, n, 0, out);
  return out;
}

std::string OccupancyPredictor::predict(const std::vector<float>& static_probabilities,
                                        const std::vector<PredictionObject>& objects,
                                        std::vector<std::vector<int8_t>>& bands)
{
  const GridGeometry& grid = geometry_;
  const size_t n = grid.size();
  if (static_probabilities.size() != n)
  {
    bands.clear();
    std::ostringstream err;
    err << "static layer has " << static_probabilities.size() << " cells, the grid " << n;
    return err.str();
  }
  Workspace& w = *ws_;
  const int8_t free_value = bands_.quantize(0.0f);
  // Static layer: 1 - P_s (-1 = unknown) and its bands, recomputed where the input changed.
  const bool all = w.last_static.size() != n;
  const bool same = !all && std::memcmp(static_probabilities.data(), w.last_static.data(), n * sizeof(float)) == 0;
  w.last_static.resize(n);
  w.ns.resize(n + kBlock);
  w.static_bands.resize(n);
  if (!same)
  {
    prepareStatic(static_probabilities.data(), n, all, w.last_static.data(), w.ns.data(), w.static_bands.data(),
                  bands_);
    w.blocked_row.assign(static_cast<size_t>(grid.height) + 1, 0);
    w.blocked_x.clear();
    const float block = static_cast<float>(params_.blocked_static_probability);
    if (block > 0.0f)
      for (int y = 0; y < grid.height; ++y)
      {
        const float* ps = static_probabilities.data() + static_cast<size_t>(y) * grid.width;
        for (int x = 0; x < grid.width; ++x)
          if (ps[x] >= block)  // (NaN: unknown, never blocked)
            w.blocked_x.push_back(x);
        w.blocked_row[static_cast<size_t>(y) + 1] = static_cast<int>(w.blocked_x.size());
      }
  }
  const bool any_blocked = !w.blocked_x.empty();
  if (w.nd.size() != n + kBlock)
    w.nd.assign(n + kBlock, 1.0f);
  w.row.resize(static_cast<size_t>(grid.width) + 2 * kBlock);
  std::vector<Footprint> footprints(objects.size());
  std::vector<bool> valid(objects.size());
  for (size_t o = 0; o < objects.size(); ++o)
    valid[o] = footprints[o].init(objects[o].cells);

  const float min_keep = static_cast<float>(params_.min_cell_probability);
  const double log_keep = min_keep > 0.0f ? std::log(static_cast<double>(min_keep)) : kLogFloor;
  bands.resize(horizons_.size());
  for (size_t k = 0; k < horizons_.size(); ++k)
  {
    const double t = horizons_[k];
    std::vector<int8_t>& out = bands[k];
    out = w.static_bands;
    auto plan = [&](Workspace::Item& it, const PredictionObject& obj, const Footprint& f, const MotionComponent& c) {
      const double r = grid.resolution_m;
      it.dense = !planObject(obj, f, c.shift_m / r, clampPsd(c.covariance_m2 / (r * r)), c.weight,
                             params_.kernel_radius_sigmas, it.g, it.layer, *w.plan, kBlock);
      if (it.dense)
      {
        const ObjectLayer& l = it.layer;
        it.bx0 = std::max(0, l.x0);
        it.by0 = std::max(0, l.y0);
        it.bx1 = std::min(grid.width, l.x0 + l.width) - 1;
        it.by1 = std::min(grid.height, l.y0 + l.height) - 1;
        it.active = it.bx0 <= it.bx1 && it.by0 <= it.by1;
        return;
      }
      int y0, y1;
      it.g.rowRange(log_keep, y0, y1);
      y0 = std::max(y0, 0);
      y1 = std::min(y1, grid.height - 1);
      it.spans.clear();
      it.bx0 = grid.width;
      it.bx1 = -1;
      RowSpan s;
      for (int y = y0; y <= y1; ++y)
        if (it.g.row(y, log_keep, 0, grid.width - 1, s))
        {
          it.spans.push_back(s);
          it.bx0 = std::min(it.bx0, s.x0);
          it.bx1 = std::max(it.bx1, s.x0 + s.n - 1);
        }
      it.active = !it.spans.empty();
      if (it.active)
      {
        it.by0 = it.spans.front().y;
        it.by1 = it.spans.back().y;
      }
    };
    // 1. Plans and boxes: an item per object and hypothesis.
    size_t items = 0;
    for (size_t o = 0; o < objects.size(); ++o)
    {
      if (!valid[o])
        continue;
      MotionComponent c[2];
      const int nc = motionComponents(objects[o], t, c);
      for (int i = 0; i < nc; ++i)
      {
        if (w.items.size() <= items)
          w.items.resize(items + 1);
        Workspace::Item& it = w.items[items++];
        it.object = o;
        it.weight = static_cast<float>(c[i].weight);
        plan(it, objects[o], footprints[o], c[i]);
      }
    }
    for (size_t i = items; i < w.items.size(); ++i)
      w.items[i].active = false;
    // 1b. Mass on static obstacles (walls, parked cars) is taken off them and given to the
    // object's other cells in proportion: a pedestrian does not walk into a wall; where it would,
    // it is more likely to be elsewhere.
    for (Workspace::Item& it : w.items)
    {
      it.redistribute = 1.0f;
      if (!it.active || !any_blocked)
        continue;
      double on_blocked = 0.0, total = 0.0;
      bool hit = false;
      auto add = [&](const BlockedRun& b, int x0, const float* vals) {
        for (const int* x = b.first; x != b.last; ++x)
          on_blocked += vals[*x - x0];
        hit |= !b.empty();
      };
      if (it.dense)
      {
        const ObjectLayer& l = it.layer;
        for (int y = it.by0; y <= it.by1; ++y)
          add(blockedColumns(w.blocked_row, w.blocked_x, y, it.bx0, it.bx1 - it.bx0 + 1), l.x0,
              l.probabilities.data() + static_cast<size_t>(y - l.y0) * l.width);
        if (hit)
          total = l.mass();
      }
      else
      {
        for (const RowSpan& r : it.spans)
        {
          const BlockedRun b = blockedColumns(w.blocked_row, w.blocked_x, r.y, r.x0, r.n);
          if (b.empty())
            continue;  // (most rows: no row generated twice)
          gaussianRow(r.a0, r.a1, it.g.decay, r.n, w.row.data());
          add(b, r.x0, w.row.data());
        }
        total = it.weight * footprints[it.object].mass;
      }
      if (hit && total > 0.0 && on_blocked > 0.0)
        it.redistribute = static_cast<float>(total / std::max(total - on_blocked, (1.0 - kMaxBlockedShare) * total));
    }
    // 2. Which objects share cells (probabilistic OR needed there only): boxes, then rows (an
    // elongated diagonal spread's box meets everything, its rows little).
    auto rowSpan = [](const Workspace::Item& it, size_t& k, int y, int& x0, int& x1) {
      if (it.dense)
      {
        x0 = it.bx0;
        x1 = it.bx1;
        return true;
      }
      while (k < it.spans.size() && it.spans[k].y < y)
        ++k;
      if (k == it.spans.size() || it.spans[k].y != y)
        return false;
      x0 = it.spans[k].x0;
      x1 = x0 + it.spans[k].n - 1;
      return true;
    };
    auto meet = [&](const Workspace::Item& a, const Workspace::Item& b) {
      if (!(a.active && b.active && a.bx0 <= b.bx1 && b.bx0 <= a.bx1 && a.by0 <= b.by1 && b.by0 <= a.by1))
        return false;
      if (a.dense && b.dense)
        return true;
      size_t ka = 0, kb = 0;
      for (int y = std::max(a.by0, b.by0); y <= std::min(a.by1, b.by1); ++y)
      {
        int a0, a1, b0, b1;
        if (rowSpan(a, ka, y, a0, a1) && rowSpan(b, kb, y, b0, b1) && a0 <= b1 && b0 <= a1)
          return true;
      }
      return false;
    };
    for (Workspace::Item& it : w.items)
      it.overlaps = false;
    for (size_t a = 0; a < w.items.size(); ++a)
      for (size_t b = a + 1; b < w.items.size(); ++b)
        if (meet(w.items[a], w.items[b]))
          w.items[a].overlaps = w.items[b].overlaps = true;
    // 3. Alone: bands written directly. Overlapping: 1 - p multiplied into nd.
    const std::ptrdiff_t total_cells = static_cast<std::ptrdiff_t>(n);
    for (Workspace::Item& it : w.items)
    {
      if (!it.active)
        continue;
      auto apply = [&](int y, int x0, int len, float* p) {
        const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(y) * grid.width + x0;
        if (it.redistribute != 1.0f)
        {
          const BlockedRun b = blockedColumns(w.blocked_row, w.blocked_x, y, x0, len);
          for (const int* x = b.first; x != b.last; ++x)
            p[*x - x0] = 0.0f;
          for (int i = 0; i < len; ++i)
            p[i] = std::min(1.0f, p[i] * it.redistribute);
        }
        if (it.overlaps)
          multiplyNotDynamic(p, len, w.nd.data() + at, min_keep);
        else
          combineAlone(p, len, w.ns.data() + at, out.data() + at, total_cells - at, min_keep, free_value);
      };
      if (it.dense)
      {
        ObjectLayer& l = it.layer;
        for (int y = it.by0; y <= it.by1; ++y)
          apply(y, it.bx0, it.bx1 - it.bx0 + 1,
                l.probabilities.data() + static_cast<size_t>(y - l.y0) * l.width + (it.bx0 - l.x0));
      }
      else
        for (const RowSpan& s : it.spans)
        {
          gaussianRow(s.a0, s.a1, it.g.decay, s.n, w.row.data());
          apply(s.y, s.x0, s.n, w.row.data());
        }
    }
    // 4. Overlapping objects: bands of the touched cells, nd reset.
    for (const Workspace::Item& it : w.items)
    {
      if (!it.active || !it.overlaps)
        continue;
      auto finish = [&](int y, int x0, int len) {
        const std::ptrdiff_t at = static_cast<std::ptrdiff_t>(y) * grid.width + x0;
        finishNotDynamic(len, w.nd.data() + at, w.ns.data() + at, out.data() + at, total_cells - at, free_value);
      };
      if (it.dense)
        for (int y = it.by0; y <= it.by1; ++y)
          finish(y, it.bx0, it.bx1 - it.bx0 + 1);
      else
        for (const RowSpan& s : it.spans)
          finish(s.y, s.x0, s.n);
    }
  }
  return "";
}

}  // namespace v2x_perception
