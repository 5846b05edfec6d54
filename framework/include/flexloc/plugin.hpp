// flexloc SDK: how a shared library declares its plugin.
//
// FLEXLOC_PLUGIN(describe) writes what a plugin library carries:
//   the ABI tag     -> a string in the ELF section ".flexloc_abi" (and the C symbol
//                      flexloc_abi_tag): SDK version, hash of the SDK headers, compiler, C++
//                      library ABI, Eigen version. The host reads it from the file before
//                      loading the library and refuses a mismatch naming the part that differs,
//                      so no code of a mismatched library ever runs (docs/design.md, "Plugin ABI");
//   flexloc_plugin() -> the PluginDescriptor: what the plugin is, its parameters, its factory.
//
//   static flexloc::PluginDescriptor describe() {
//       flexloc::PluginDescriptor d;
//       d.info = {"beam_modal", flexloc::PluginKind::structure, "1.0", "Simply supported beam ...",
//                 beam_options().specs()};   // flexloc::Options<BeamSpec> (options.hpp)
//       d.create_structure = [](const flexloc::StructureSetup& s) { return std::make_unique<Beam>(s); };
//       return d;
//   }
//   FLEXLOC_PLUGIN(describe)
//
// A plugin is built with the same compiler (and version), standard library ABI and Eigen as the
// host, against the headers of the host's SDK: the CMake package (find_package(flexloc) and
// flexloc_add_plugin, docs/writing-plugins.md) takes care of that.
//
// Contract: what plugins return (docs/design.md, "Derivative contract"). The host checks it and
// reports a plugin that breaks it by name and rule (Error, exit 1; a NaN/Inf is a
// NumericalError "plugin_value_not_finite", exit 3), never a crash or a silently lost gradient.
// - Derivatives (types.hpp, Differentiable): when requested, every `d` list holds exactly one
//   entry per design variable, of the value's shape; a value that does not depend on x carries
//   zero matrices - an empty list never means zero. When not requested, `d` is empty.
// - StructureModel: n = design_variables().size() > 0; design_bounds() and initial_design() of
//   size n. modal_plant(x, derivatives): N > 0 modes with omega > 0, zeta >= 0 (size N);
//   disturbance_input N x n_d, control_input N x n_u, sensor_output n_u x N, error_output
//   n_e x N; labels empty or one per channel; all finite; with `derivatives`, omega and the four
//   matrices carry n derivatives each.
// - ControllerObjective::evaluate: J finite; with request.gradient, `gradient` has n finite
//   entries (without, it is empty); each of `tables` has one label per row and per column of its
//   values. Signs: the plant measures y = -(measured rate + noise)
//   (eq. 2.56, docs/design.md "Conventions"), so u = k y with k > 0 is damping rate feedback.
// - ControllerMatrices given to close_loop / evaluate_observer_closed_loop: A_K nk x nk, B_K
//   nk x n_y, C_K n_u x nk, each with exactly plant.design_size() derivatives; ObserverGains
//   (closed_loop.hpp, SDK 3.1) the same for B_K n x n_y and C_K n_u x n, A_K implied.
// - Weighting::generalized_plant (weighting.hpp): A n x n, B1 n x (n_d + n_y), B2 n x n_u,
//   C1 (n_u + n_e) x n, C2 n_y x n, D11/D12/D21/D22 to match; physical_states = 2 N <= n;
//   `blocks` (sizes 1 or 2) cover the states 0..n-1 in order; labels empty or one per channel;
//   all finite; every matrix carries as many derivatives as the modal plant.
// flexloc/testing/plugin_checks.hpp checks derivatives against finite differences.
#pragma once

#include "flexloc/constraints.hpp"
#include "flexloc/controller.hpp"
#include "flexloc/optimizer.hpp"
#include "flexloc/options.hpp"
#include "flexloc/parameters.hpp"
#include "flexloc/sdk_abi.hpp"  // FLEXLOC_SDK_VERSION, FLEXLOC_SDK_HEADERS_HASH (generated)
#include "flexloc/structure.hpp"
#include "flexloc/weighting.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

#define FLEXLOC_STRINGIFY_(x) #x
#define FLEXLOC_STRINGIFY(x) FLEXLOC_STRINGIFY_(x)

#if defined(__clang__)
#define FLEXLOC_ABI_COMPILER_ "clang " __clang_version__
#elif defined(__GNUC__)
#define FLEXLOC_ABI_COMPILER_ "gcc " __VERSION__
#else
#define FLEXLOC_ABI_COMPILER_ "unknown " __VERSION__
#endif
#if defined(_GLIBCXX_USE_CXX11_ABI)
#define FLEXLOC_ABI_STDLIB_ "libstdc++ cxx11abi=" FLEXLOC_STRINGIFY(_GLIBCXX_USE_CXX11_ABI)
#elif defined(_LIBCPP_VERSION)
#define FLEXLOC_ABI_STDLIB_ "libc++ " FLEXLOC_STRINGIFY(_LIBCPP_VERSION)
#else
#define FLEXLOC_ABI_STDLIB_ "unknown"
#endif

/// What a plugin must share with the host, as `key=value;...`, evaluated where it is expanded (in
/// the plugin's compilation, with the plugin's compiler and flags):
///   sdk      FLEXLOC_SDK_VERSION
///   headers  FLEXLOC_SDK_HEADERS_HASH: the SDK headers' content the plugin was compiled against
///   compiler compiler and version
///   stdlib   C++ standard library and its ABI (_GLIBCXX_USE_CXX11_ABI)
///   eigen    Eigen version (the SDK's types hold Eigen matrices)
///   eigen_align  EIGEN_MAX_ALIGN_BYTES: how Eigen aligns (and so frees) the memory a matrix owns;
///            the SDK pins it to 16 for every instruction set (flexloc::core's interface)
#define FLEXLOC_ABI_TAG                                                                           \
    "sdk=" FLEXLOC_SDK_VERSION ";headers=" FLEXLOC_SDK_HEADERS_HASH ";compiler=" FLEXLOC_ABI_COMPILER_ \
    ";stdlib=" FLEXLOC_ABI_STDLIB_ ";eigen=" FLEXLOC_STRINGIFY(EIGEN_WORLD_VERSION) "."          \
    FLEXLOC_STRINGIFY(EIGEN_MAJOR_VERSION) "." FLEXLOC_STRINGIFY(EIGEN_MINOR_VERSION)            \
    ";eigen_align=" FLEXLOC_STRINGIFY(EIGEN_MAX_ALIGN_BYTES)

/// The section of a plugin file that holds its ABI tag (read by the host without loading it).
#define FLEXLOC_ABI_SECTION ".flexloc_abi"
/// Defines the tag (FLEXLOC_PLUGIN does; the host's tests use it to forge mismatched tags).
#define FLEXLOC_DEFINE_ABI_TAG_(text)                                                          \
    extern "C" __attribute__((visibility("default"), used, section(FLEXLOC_ABI_SECTION)))    \
    const char flexloc_abi_tag[] = text;

namespace flexloc {

enum class PluginKind { structure, controller, optimizer, constraints, weighting };

const char* to_string(PluginKind kind);

struct PluginInfo {
    std::string name;         ///< what configs write in `plugin = "..."`
    PluginKind kind = PluginKind::structure;
    std::string version;
    std::string description;  ///< one line
    std::vector<ParameterSpec> parameters;              ///< keys of the plugin's section
    std::vector<ParameterSpec> pair_parameters;         ///< structures: keys of each [[actuator]]
    std::vector<ParameterSpec> disturbance_parameters;  ///< structures, weightings: their keys of each [[disturbance]]
};

/// What a constraint plugin is built from.
struct ConstraintSetup {
    ParameterSet parameters;               ///< its [[constraints]] entry
    std::vector<std::string> variables;    ///< design variable names
    Bounds bounds;                         ///< the structure's design bounds
    StructureSetup structure;              ///< geometry of the structure, pairs and disturbances
};

/// What a weighting plugin is built from.
struct WeightingSetup {
    ParameterSet parameters;                 ///< its [weights] section
    std::vector<ParameterSet> disturbances;  ///< its keys (disturbance_parameters) of each [[disturbance]] entry
    ModalPlant start;                        ///< the structure's modal plant at the start point, no derivatives:
                                             ///< channel counts, labels, frequencies
    std::string config_path;                 ///< the config file: file names in parameters are relative to its directory
};

struct PluginDescriptor {
    PluginInfo info;
    // Exactly the factory of the plugin's kind is set.
    std::function<std::unique_ptr<StructureModel>(const StructureSetup&)> create_structure;
    std::function<std::unique_ptr<ControllerObjective>(const ParameterSet&)> create_controller;
    std::function<std::unique_ptr<Optimizer>(const ParameterSet&)> create_optimizer;
    std::function<std::unique_ptr<ConstraintSet>(const ConstraintSetup&)> create_constraints;
    std::function<std::unique_ptr<Weighting>(const WeightingSetup&)> create_weighting;
};

/// The descriptor of a controller plugin whose class is constructible from its options struct P:
/// `return flexloc::controller_plugin<MyController>("name", "1.0", "...", my_options());` with
/// my_options() an Options<P> (options.hpp); the factory reads the validated section into a P.
template <class Controller, class P>
PluginDescriptor controller_plugin(std::string name, std::string version, std::string description,
                                   Options<P> options) {
    PluginDescriptor d;
    d.info = {std::move(name), PluginKind::controller, std::move(version), std::move(description), options.specs(),
              {}, {}};
    d.create_controller = [options](const ParameterSet& set) -> std::unique_ptr<ControllerObjective> {
        return std::make_unique<Controller>(options.read(set));
    };
    return d;
}

/// The same for an optimizer plugin whose class is constructible from its options struct P.
template <class Method, class P>
PluginDescriptor optimizer_plugin(std::string name, std::string version, std::string description, Options<P> options) {
    PluginDescriptor d;
    d.info = {std::move(name), PluginKind::optimizer, std::move(version), std::move(description), options.specs(),
              {}, {}};
    d.create_optimizer = [options](const ParameterSet& set) -> std::unique_ptr<Optimizer> {
        return std::make_unique<Method>(options.read(set));
    };
    return d;
}

}  // namespace flexloc

#define FLEXLOC_PLUGIN(describe_function)                                                    \
    FLEXLOC_DEFINE_ABI_TAG_(FLEXLOC_ABI_TAG)                                                 \
    extern "C" __attribute__((visibility("default"))) const ::flexloc::PluginDescriptor*     \
    flexloc_plugin() {                                                                       \
        static const ::flexloc::PluginDescriptor descriptor = describe_function();           \
        return &descriptor;                                                                  \
    }
