#include "spectrum_weighting.hpp"

#include "channel_weights.hpp"
#include "spectrum_fit.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>
#include <fmt/ranges.h>

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>

namespace flexloc::weightings {

namespace {

namespace fs = std::filesystem;

// The text as a finite double, or nothing.
bool parse_number(const std::string& text, double& value) {
    char* end = nullptr;
    errno = 0;
    value = std::strtod(text.c_str(), &end);
    return end != text.c_str() && *end == '\0' && errno != ERANGE && std::isfinite(value);
}

std::vector<std::string> fields_of(const std::string& line) {
    std::vector<std::string> fields;
    std::string field;
    for (char ch : line + ',') {
        if (ch == ',' || ch == ';' || ch == ' ' || ch == '\t') {
            if (!field.empty()) fields.push_back(field);
            field.clear();
        } else {
            field += ch;
        }
    }
    return fields;
}

// The transfer-function weights with W_dist fitted to a spectrum; notes() say how well.
class FittedWeighting final : public TransferFunctionWeighting {
public:
    FittedWeighting(SignalWeights weights, std::vector<std::string> notes)
        : TransferFunctionWeighting(std::move(weights)), notes_(std::move(notes)) {}
    std::vector<std::string> notes() const override { return notes_; }

private:
    std::vector<std::string> notes_;
};

}  // namespace

SpectrumSamples read_spectrum(const std::string& path, const std::string& config_path, bool hertz,
                              const ParameterSet& set, const std::string& name) {
    fs::path file(path);
    if (file.is_relative() && !config_path.empty()) file = fs::path(config_path).parent_path() / file;
    SpectrumSamples s;
    s.file = file.lexically_normal().string();
    errno = 0;
    std::ifstream in(file);
    const int open_error = errno;
    std::error_code ec;
    const bool directory = fs::is_directory(file, ec);
    if (path.empty() || !in || directory)
        throw set.error(name,
                        fmt::format("cannot read the spectrum file {}: {}", s.file,
                                    path.empty()  ? "no file is named"
                                    : directory   ? "it is a directory"
                                    : open_error ? std::strerror(open_error)
                                                 : "cannot open it"),
                        "give a CSV file of `frequency, psd` lines; a relative path is relative to the directory of the "
                        "config file");
    const std::string key = set.section() + "." + name;
    auto bad = [&](int line, const std::string& problem, const std::string& fix) {
        return ConfigError(SourceLocation{s.file, line, 0}, key, problem, fix);
    };
    std::string text;
    int line = 0;
    bool first = true;
    while (std::getline(in, text)) {
        ++line;
        if (!text.empty() && text.back() == '\r') text.pop_back();
        const auto begin = text.find_first_not_of(" \t");
        if (begin == std::string::npos || text[begin] == '#') continue;
        const std::vector<std::string> fields = fields_of(text);
        if (fields.size() != 2)
            throw bad(line, fmt::format("{} fields where 2 are expected (frequency, psd)", fields.size()),
                      "write each line as two numbers: frequency, psd");
        double f = 0.0, psd = 0.0;
        const bool f_ok = parse_number(fields[0], f), psd_ok = parse_number(fields[1], psd);
        if (first && !f_ok && !psd_ok) {  // a header such as `omega,psd`
            first = false;
            continue;
        }
        first = false;
        if (!f_ok || !psd_ok)
            throw bad(line, fmt::format("'{}' is not a (finite) number", f_ok ? fields[1] : fields[0]),
                      "write each line as two numbers: frequency, psd");
        const double omega = hertz ? 2.0 * M_PI * f : f;
        if (omega < 0.0) throw bad(line, fmt::format("frequency {} is negative", fields[0]), "give frequencies >= 0");
        if (!s.omega.empty() && !(omega > s.omega.back()))
            throw bad(line, fmt::format("frequency {} does not increase on the line before", fields[0]),
                      "sort the samples by frequency, each frequency once");
        if (!(psd > 0.0))
            throw bad(line, fmt::format("PSD {} is {}: a power spectrum is positive", fields[1], psd < 0.0 ? "negative" : "zero"),
                      "remove the sample or give the measured positive value");
        s.omega.push_back(omega);
        s.psd.push_back(psd);
    }
    if (in.bad()) throw set.error(name, fmt::format("reading the spectrum file {} failed", s.file), "check the file");
    return s;
}

Options<SpectrumOptions> disturbance_spectrum_options() {
    using S = SpectrumOptions;
    Options<S> o;
    o.string("spectrum", &S::spectrum,
             "CSV file of the disturbance power spectrum, lines `frequency, psd` (the PSD is fitted as |W_dist(jw)|^2), "
             "relative to the config file's directory; for every [[disturbance]] without a spectrum of its own");
    o.choice("frequency_unit", &S::hertz, {{"rad/s", false}, {"Hz", true}},
             "unit of the file's frequency column (the PSD column is used as given)");
    o.integer("order", &S::order, "poles of the fitted W_dist").in(1, 8);
    o.integer("numerator_order", &S::numerator_order, "zeros of the fitted W_dist (at most order)").in(0, 8);
    o.real("max_error_db", &S::max_error_db, "dB",
           "largest accepted fit error max |10 log10(|W_dist(jw)|^2 / PSD)| over the samples; a worse fit is a config "
           "error")
        .above(0.0);
    o.include(&S::channels, channel_weight_options());
    o.check("numerator_order", [](const S& s) { return s.numerator_order <= s.order; },
            "more zeros than poles would make W_dist improper", "give numerator_order <= order");
    return o;
}

Options<DisturbanceSpectrum> disturbance_spectrum_disturbance_options() {
    Options<DisturbanceSpectrum> o;
    o.string("spectrum", &DisturbanceSpectrum::spectrum,
             "CSV file of this disturbance's power spectrum (as [weights] spectrum; \"\": the one of [weights])");
    return o;
}

namespace {

// The W_dist fitted to the spectrum file named by `set`'s key `name`, with the orders and the
// accepted error of [weights] `ws`; every problem is a ConfigError at that key (or its file).
// `label` says which channels the fit serves, for the notes.
struct FittedSpectrum {
    TransferFunction weight;
    std::vector<std::string> notes;
};
FittedSpectrum fit_spectrum_file(const SpectrumOptions& ws, const std::string& file, const ParameterSet& set,
                                 const std::string& name, const std::string& config_path, const std::string& label) {
    const int poles = ws.order, zeros = ws.numerator_order;
    const SpectrumSamples s = read_spectrum(file, config_path, ws.hertz, set, name);
    const int needed = poles + zeros + 2;
    if (static_cast<int>(s.omega.size()) < needed)
        throw set.error(name,
                        fmt::format("{} has {} samples; a fit with {} poles and {} zeros needs at least {}", s.file,
                                    s.omega.size(), poles, zeros, needed),
                        "give more samples, or lower order and numerator_order");
    SpectrumFit fit;
    try {
        fit = fit_spectrum(s.omega, s.psd, poles, zeros);
    } catch (const NumericalError& e) {
        throw set.error(name, fmt::format("fitting W_dist to {}: {}", s.file, e.what()),
                        "try another order or numerator_order (fewer for a noisy spectrum), or smooth the spectrum");
    }
    const double limit = ws.max_error_db;
    if (!(fit.max_error_db <= limit))
        throw set.error(name,
                        fmt::format("W_dist with {} poles and {} zeros misses the spectrum of {} by up to {:.3g} dB (at w = "
                                    "{:.6g} rad/s; rms {:.3g} dB), more than max_error_db = {:g}",
                                    poles, zeros, s.file, fit.max_error_db, fit.max_error_omega, fit.rms_error_db, limit),
                        "raise order (and numerator_order for a spectrum that flattens), smooth the spectrum, or accept "
                        "the fit with a larger max_error_db");
    check_weight(fit.weight, set, name);  // e.g. two fitted poles too close for the modal realization
    return {fit.weight,
            {fmt::format("{} fitted to {} ({} samples, w = {:.4g} .. {:.4g} rad/s): {} poles, {} zeros; max error {:.3g} "
                         "dB at w = {:.4g} rad/s, rms {:.3g} dB",
                         label, s.file, s.omega.size(), s.omega.front(), s.omega.back(), poles, zeros, fit.max_error_db,
                         fit.max_error_omega, fit.rms_error_db),
             fmt::format("{} = {{num = [{:.6g}], den = [{:.6g}]}}", label, fmt::join(fit.weight.num, ", "),
                         fmt::join(fit.weight.den, ", "))}};
}

}  // namespace

std::unique_ptr<Weighting> make_disturbance_spectrum_weighting(const WeightingSetup& setup) {
    const ParameterSet& ws = setup.parameters;
    const SpectrumOptions options = disturbance_spectrum_options().read(ws);
    std::vector<std::string> own_files;
    const Options<DisturbanceSpectrum> entry_options = disturbance_spectrum_disturbance_options();
    for (const ParameterSet& entry : setup.disturbances) own_files.push_back(entry_options.read(entry).spectrum);
    // A [[disturbance]] with a spectrum of its own gets its own fit; the others share the fit of
    // [weights] spectrum (made once, when one of them needs it).
    const auto channels = static_cast<size_t>(setup.start.disturbance_input.value.cols());
    std::vector<size_t> shared_channels;  // 1-based, as the config numbers the entries
    for (size_t i = 0; i < channels; ++i)
        if (i >= own_files.size() || own_files[i].empty())
            shared_channels.push_back(i + 1);
    std::vector<std::string> notes;
    std::vector<TransferFunction> disturbance(channels);
    if (!shared_channels.empty()) {
        if (options.spectrum.empty()) {
            const ParameterSet& first = setup.disturbances.at(shared_channels.front() - 1);
            throw first.error("spectrum", "this disturbance has no spectrum, and [weights] names none",
                              "give spectrum = \"file.csv\" here or in [weights] (a CSV file of frequency, psd)");
        }
        const FittedSpectrum shared = fit_spectrum_file(
            options, options.spectrum, ws, "spectrum", setup.config_path,
            shared_channels.size() == channels ? std::string("W_dist")
                                               : fmt::format("W_dist (disturbance {})", fmt::join(shared_channels, ", ")));
        for (size_t i : shared_channels) disturbance[i - 1] = shared.weight;
        notes = shared.notes;
    }
    for (size_t i = 0; i < channels && i < setup.disturbances.size(); ++i) {
        const ParameterSet& entry = setup.disturbances[i];
        if (own_files[i].empty()) continue;
        FittedSpectrum own = fit_spectrum_file(options, own_files[i], entry, "spectrum", setup.config_path,
                                               fmt::format("W_dist (disturbance {})", i + 1));
        disturbance[i] = std::move(own.weight);
        notes.insert(notes.end(), own.notes.begin(), own.notes.end());
    }
    return std::make_unique<FittedWeighting>(channel_weights(setup, options.channels, std::move(disturbance)),
                                             std::move(notes));
}

PluginDescriptor disturbance_spectrum_plugin() {
    return weighting_plugin("disturbance_spectrum",
                            "W_dist fitted to a measured disturbance power spectrum (CSV): a stable, minimum-phase "
                            "rational filter with |W_dist(jw)|^2 ~ PSD; W_er, W_in, W_sn as in transfer_function",
                            disturbance_spectrum_options().specs(), disturbance_spectrum_disturbance_options().specs(),
                            make_disturbance_spectrum_weighting);
}

}  // namespace flexloc::weightings
