#include "flexloc/engine/provenance.hpp"

#include <filesystem>
#include <variant>

namespace flexloc::engine {

using nlohmann::json;

json parameter_json(const ParameterValue& value) {
    struct Visitor {
        json operator()(std::monostate) const { return nullptr; }
        json operator()(double d) const { return d; }
        json operator()(long long i) const { return i; }
        json operator()(bool b) const { return b; }
        json operator()(const std::string& s) const { return s; }
        json operator()(const std::vector<double>& l) const { return l; }
        json operator()(const TransferFunction& tf) const { return json{{"num", tf.num}, {"den", tf.den}}; }
    };
    return std::visit(Visitor{}, value);
}

json resolved_config_json(const Case& c) {
    json out = json::object();
    for (const ParameterSet& s : c.sections) {
        // "actuator[2]" -> out["actuator"][1]; "structure" -> out["structure"].
        const std::string& name = s.section();
        const auto bracket = name.find('[');
        json* target = &out[name.substr(0, bracket)];
        if (bracket != std::string::npos) {
            const std::size_t index = std::stoul(name.substr(bracket + 1)) - 1;
            if (!target->is_array()) *target = json::array();
            while (target->size() <= index) target->push_back(json::object());
            target = &(*target)[index];
        }
        for (const auto& [key, value] : s.values()) (*target)[key] = parameter_json(value);
    }
    out["structure"]["plugin"] = c.structure_plugin;
    out["weights"]["plugin"] = c.weighting_plugin;
    out["controller"]["plugin"] = c.controller_plugin;
    if (!c.optimizer_plugin.empty()) out["optimizer"]["plugin"] = c.optimizer_plugin;
    for (std::size_t i = 0; i < c.constraint_plugins.size(); ++i) out["constraints"][i]["plugin"] = c.constraint_plugins[i];
    return out;
}

json plugin_json(const PluginHost& host, const std::string& name, PluginKind kind) {
    const PluginDescriptor& d = host.find(name, kind);
    const std::string& path = host.library_path(name, kind);
    std::error_code ec;
    const std::filesystem::path library = std::filesystem::absolute(path, ec);
    return {{"kind", to_string(kind)}, {"name", name}, {"version", d.info.version},
            {"library", ec ? path : library.lexically_normal().string()}};
}

json plugins_json(const Case& c, const PluginHost& host) {
    json out = json::array();
    auto add = [&](const std::string& name, PluginKind kind) { out.push_back(plugin_json(host, name, kind)); };
    add(c.structure_plugin, PluginKind::structure);
    add(c.weighting_plugin, PluginKind::weighting);
    for (const std::string& name : c.constraint_plugins) add(name, PluginKind::constraints);
    add(c.controller_plugin, PluginKind::controller);
    if (!c.optimizer_plugin.empty()) add(c.optimizer_plugin, PluginKind::optimizer);
    return out;
}

json provenance_json(const Case& c, const PluginHost& host, unsigned seed) {
    const BuildInfo& b = build_info();
    return {{"version", b.version}, {"commit", b.commit}, {"abi_tag", b.abi_tag}, {"compiler", b.compiler},
            {"plugins", plugins_json(c, host)}, {"config", resolved_config_json(c)}, {"seed", seed}};
}

}  // namespace flexloc::engine
