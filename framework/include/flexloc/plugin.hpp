// flexloc SDK: how a shared library declares its plugin.
//
// A plugin library exports two C symbols, written by FLEXLOC_PLUGIN:
//   flexloc_abi_tag()  -> the SDK version and compiler it was built with; the host refuses a
//                         library whose tag differs from its own before touching any C++ type;
//   flexloc_plugin()   -> the PluginDescriptor: what the plugin is, its parameters, its factory.
//
//   static flexloc::PluginDescriptor describe() {
//       flexloc::PluginDescriptor d;
//       d.info = {"beam_modal", flexloc::PluginKind::structure, "1.0", "Simply supported beam ...",
//                 {/* ParameterSpec ... */}};
//       d.create_structure = [](const flexloc::StructureSetup& s) { return std::make_unique<Beam>(s); };
//       return d;
//   }
//   FLEXLOC_PLUGIN(describe)
#pragma once

#include "flexloc/constraints.hpp"
#include "flexloc/controller.hpp"
#include "flexloc/optimizer.hpp"
#include "flexloc/parameters.hpp"
#include "flexloc/structure.hpp"

#include <functional>
#include <memory>
#include <string>
#include <vector>

#define FLEXLOC_SDK_VERSION "1"
#define FLEXLOC_STRINGIFY_(x) #x
#define FLEXLOC_STRINGIFY(x) FLEXLOC_STRINGIFY_(x)
/// SDK version + compiler + C++ library ABI: plugins must match the host exactly.
#define FLEXLOC_ABI_TAG \
    "flexloc-sdk-" FLEXLOC_SDK_VERSION ";" __VERSION__ ";cxx11abi=" FLEXLOC_STRINGIFY(_GLIBCXX_USE_CXX11_ABI)

namespace flexloc {

enum class PluginKind { structure, controller, optimizer, constraints };

const char* to_string(PluginKind kind);

struct PluginInfo {
    std::string name;         ///< what configs write in `plugin = "..."`
    PluginKind kind = PluginKind::structure;
    std::string version;
    std::string description;  ///< one line
    std::vector<ParameterSpec> parameters;              ///< keys of the plugin's section
    std::vector<ParameterSpec> pair_parameters;         ///< structures: keys of each [[actuator]]
    std::vector<ParameterSpec> disturbance_parameters;  ///< structures: keys of each [[disturbance]]
};

/// What a constraint plugin is built from.
struct ConstraintSetup {
    ParameterSet parameters;               ///< its [[constraints]] entry
    std::vector<std::string> variables;    ///< design variable names
    Bounds bounds;                         ///< the structure's design bounds
    StructureSetup structure;              ///< geometry of the structure, pairs and disturbances
};

struct PluginDescriptor {
    PluginInfo info;
    // Exactly the factory of the plugin's kind is set.
    std::function<std::unique_ptr<StructureModel>(const StructureSetup&)> create_structure;
    std::function<std::unique_ptr<ControllerObjective>(const ParameterSet&)> create_controller;
    std::function<std::unique_ptr<Optimizer>(const ParameterSet&)> create_optimizer;
    std::function<std::unique_ptr<ConstraintSet>(const ConstraintSetup&)> create_constraints;
};

/// The descriptor of a controller plugin whose class is constructible from its validated
/// ParameterSet: `return flexloc::controller_plugin<MyController>("name", "1.0", "...", specs);`
template <class Controller>
PluginDescriptor controller_plugin(std::string name, std::string version, std::string description,
                                   std::vector<ParameterSpec> parameters) {
    PluginDescriptor d;
    d.info.name = std::move(name);
    d.info.kind = PluginKind::controller;
    d.info.version = std::move(version);
    d.info.description = std::move(description);
    d.info.parameters = std::move(parameters);
    d.create_controller = [](const ParameterSet& set) -> std::unique_ptr<ControllerObjective> {
        return std::make_unique<Controller>(set);
    };
    return d;
}

}  // namespace flexloc

#define FLEXLOC_PLUGIN(describe_function)                                                   \
    extern "C" __attribute__((visibility("default"))) const char* flexloc_abi_tag() {       \
        return FLEXLOC_ABI_TAG;                                                             \
    }                                                                                       \
    extern "C" __attribute__((visibility("default"))) const ::flexloc::PluginDescriptor*    \
    flexloc_plugin() {                                                                      \
        static const ::flexloc::PluginDescriptor descriptor = describe_function();          \
        return &descriptor;                                                                 \
    }
