// The disturbance_spectrum weighting: W_dist fitted to a measured disturbance power spectrum
// (a CSV file), the other weights as in the transfer_function plugin.
#pragma once

#include "channel_weights.hpp"
#include "flexloc/plugin.hpp"

#include <memory>
#include <string>
#include <vector>

namespace flexloc::weightings {

/// A sampled power spectrum as read from its file.
struct SpectrumSamples {
    std::string file;            ///< the path as opened
    std::vector<double> omega;   ///< rad/s, >= 0, strictly increasing
    std::vector<double> psd;     ///< > 0
};

/// Reads `frequency,psd` lines (comma, semicolon, tab or space separated; `#` comments and blank
/// lines skipped; an optional header as the first line). `path` is relative to the directory of
/// `config_path` (the working directory when that is empty). `hertz`: the frequency column is in
/// Hz (converted to rad/s). Every problem is a ConfigError: a missing or unreadable file at the
/// key `name` of `set`, a bad line at that line of the CSV file, naming the key.
SpectrumSamples read_spectrum(const std::string& path, const std::string& config_path, bool hertz,
                              const ParameterSet& set, const std::string& name);

/// Keys of [weights]: the spectrum file, its frequency unit, the orders and the accepted error,
/// and the other weights (channel_weight_options()).
struct SpectrumOptions {
    std::string spectrum;                 ///< CSV file; "": every [[disturbance]] names its own
    bool hertz = false;                   ///< frequency_unit = "Hz" (default "rad/s")
    int order = 2;                        ///< poles of the fitted W_dist
    int numerator_order = 0;              ///< its zeros, at most order
    double max_error_db = 3.0;            ///< largest accepted fit error
    ChannelWeights channels;              ///< W_er, W_in, W_sn
};
Options<SpectrumOptions> disturbance_spectrum_options();
/// Keys of each [[disturbance]]: `spectrum`, a file of that channel's own (default: [weights]').
struct DisturbanceSpectrum {
    std::string spectrum;
};
Options<DisturbanceSpectrum> disturbance_spectrum_disturbance_options();

/// The plugin's weighting: each disturbance channel's W_dist fitted to its own spectrum or to
/// that of [weights]; its notes() give each fitted W_dist and its fit error.
std::unique_ptr<Weighting> make_disturbance_spectrum_weighting(const WeightingSetup& setup);
/// Its descriptor (plugin.cpp).
PluginDescriptor disturbance_spectrum_plugin();

}  // namespace flexloc::weightings
