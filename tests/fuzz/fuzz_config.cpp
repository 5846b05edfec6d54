// libFuzzer target: the config parser and the case loader on arbitrary bytes (issue 14).
//
// The input is a TOML case file. Whatever it holds, parsing it and loading the case (every plugin
// section validated, the structure built, the modal plant at the start point, weights, constraints,
// controller) must end either in a case or in a flexloc::Error (ConfigError, NumericalError,
// PluginError, UsageError): any other exception, a signal or a sanitizer report is a finding.
//
// Built only with clang and -DFLEXLOC_FUZZ=ON (scripts/fuzz.sh), which instruments the whole
// build, plugins included, so coverage reaches into the plugins' config checks. The process runs
// with its address space capped (kAddressSpace): the model size checks then refuse what would not
// fit in it, as they do under `ulimit -v`, instead of letting a legitimately large model on a big
// machine grow past libFuzzer's memory limit.
#include "flexloc/engine/config.hpp"
#include "flexloc/engine/pipeline.hpp"
#include "flexloc/engine/plugin_host.hpp"

#include "flexloc/errors.hpp"

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <sys/resource.h>

namespace {

constexpr rlim_t kAddressSpace = rlim_t{3} << 30;  // 3 GiB, below libFuzzer's -rss_limit_mb of 4096

const flexloc::engine::PluginHost& host() {
    // This build's plugins (FLEXLOC_FUZZ_PLUGIN_DIR), loaded once for every input.
    static const flexloc::engine::PluginHost plugins({FLEXLOC_FUZZ_PLUGIN_DIR});
    return plugins;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
    const rlimit limit{kAddressSpace, kAddressSpace};
    if (::setrlimit(RLIMIT_AS, &limit) != 0) {
        std::perror("fuzz_config: setrlimit(RLIMIT_AS)");
        std::abort();
    }
    if (host().plugins().empty()) {
        std::fprintf(stderr, "fuzz_config: no plugins in %s\n", FLEXLOC_FUZZ_PLUGIN_DIR);
        std::abort();
    }
    // A thesis case must load through every stage, or each input would end at the first missing
    // plugin and only the parser would be fuzzed (it happened once: the weighting kind was new).
    try {
        (void)flexloc::engine::load_case(flexloc::engine::Config::load(FLEXLOC_FUZZ_PROBE_CONFIG), host(), false);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "fuzz_config: the probe case %s does not load with this build's plugins: %s\n",
                     FLEXLOC_FUZZ_PROBE_CONFIG, e.what());
        std::abort();
    }
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string text(reinterpret_cast<const char*>(data), size);
    try {
        const flexloc::engine::Config config = flexloc::engine::Config::parse(text, "fuzz.toml");
        const flexloc::engine::Case c = flexloc::engine::load_case(config, host(), false);
        (void)c;
    } catch (const flexloc::Error&) {
        // the documented outcome of bad input
    }
    return 0;
}
