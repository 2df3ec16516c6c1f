// Similarity against field distance (#19): where the similarity effect holds and how fast it fades.
//
// The contamination sits a distance d in front of the stop, so two sources r px apart see beam footprints
// on it shifted by s = d * r * pitch / f (docs/psf-similarity.md, "Geometry"). Their scattered fields
// correlate as the two footprints overlap: the overlap fraction of two discs of diameter D = f / N whose
// centres are s apart, ov(s / D) = (2/pi) (acos x - x sqrt(1 - x^2)), which reaches 0 at s = D. The
// log-PSF similarity falls as a power of it, above a step at the smallest shifts (the specular core and
// the scattered light interfere; that part decorrelates within the contamination's own structure):
//
//   sim(r) = floor + A * ov(r / r0)^1.5,   r0 = D f / (d pitch)   (the distance at which the footprints part)
//
// The exponent lies between the speckle intensity's |mu|^2 = ov^2 and the halo envelope's linear ov; it is
// calibrated once on the sim (docs/psf-similarity.md, "Geometry"), the same for every d. floor and A are
// fitted by least squares for each r0, r0 by a search — on every pair of points when given (each pair is
// two more patches of the same glass), else on the curve against the reference; d = D f / (r0 pitch).
#pragma once
#include <optional>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>

namespace flarerig {

struct FieldFitOptions {
  double threshold = 0.95;                // the radius is where the similarity first falls below this
  std::optional<double> focal_length_mm;  // from the frames' metadata: needed for degrees
  std::optional<double> f_number;         // footprint diameter D = f / N: needed for d
  std::optional<double> pixel_pitch_mm;   // unset: a 36 mm wide (full-frame) sensor is assumed
  int pupil_px_per_radius = 64;           // the unit of shift_px_per_deg: the sim's pupil grid (PupilGrid{})
};

struct FieldFit {
  double threshold = 0.95;
  std::vector<std::pair<double, double>> curve;  // (distance from the reference px, log-NCC), by distance
  std::optional<double> radius_px, radius_mm;    // similarity >= threshold within; null: never below
  // The nearest scored point is already below the threshold: no point measured the crossing, radius_px is
  // that point's distance and the radius is below it (a bound: the grid is too coarse there).
  bool radius_is_bound = false;
  std::optional<double> fit_radius_px;  // where the fitted curve crosses the threshold (an estimate)
  bool declines = false;                // the similarity measurably falls with distance
  std::optional<double> r0_px;          // where the footprints part (fit), when it declines
  double floor = 1, amplitude = 0, rms = 0;
  size_t fit_samples = 0;                  // how many (distance, similarity) samples the shape was fitted to
  bool fit_on_pairs = false;               // those were every pair of points (else the curve against the reference)
  bool knee_observed = false;              // r0 inside the measured distances (else the fit extrapolates)
  std::optional<double> shift_px_per_deg;  // footprint shift per degree of field angle, pupil px
  std::optional<double> fitted_d_mm;
  double pixel_pitch_mm = 0;
  bool pitch_assumed = false;
  bool flagged = false;  // the similarity falls below the threshold inside the measured field
  std::string flag;      // why it is flagged (empty when not)
  std::string note;      // how the fit went
  // sim(r) of the fit (floor + A ov(r / r0)^1.5); 1 when it does not decline.
  double model(double r) const;
  // The "field_similarity" object (docs/psf-similarity.md lists the keys).
  nlohmann::json to_json() const;
};

// Footprint overlap fraction of two equal discs whose centres are x diameters apart.
double footprint_overlap(double x);
// The exponent of the overlap in the similarity's shape (calibrated once on the sim, see above).
inline constexpr double kFieldShapeExponent = 1.5;
// ov(x)^kFieldShapeExponent: how the similarity above its floor falls as the footprints part.
double field_similarity_shape(double x);

// `points`: (distance from the reference px, log-NCC) of every scored point but the reference: the curve
// and the radius. `pairs` (optional): (distance px, log-NCC) of every scored pair of points, the reference's
// included: the shape is fitted to them when there are at least as many as points. Frame width for the
// assumed pixel pitch.
FieldFit fit_field_similarity(std::vector<std::pair<double, double>> points, int frame_width,
                              const FieldFitOptions& options = {}, std::vector<std::pair<double, double>> pairs = {});

// The curve as a picture: points, the fit, the threshold and the radius.
cv::Mat render_field_curve(const FieldFit& fit);

}  // namespace flarerig
