// flexloc SDK: a plugin's options, each declared once and bound to the struct member it fills.
//
//   struct GradientDescentOptions {
//       double alpha_hat = 0.3;   // the member initializer is the declared default
//       double initial_step = 0.1;
//       double min_step = 1e-12;
//       int max_iterations = 200;
//   };
//
//   flexloc::Options<GradientDescentOptions> options() {
//       using O = GradientDescentOptions;
//       flexloc::Options<O> o;
//       o.real("alpha_hat", &O::alpha_hat, "", "Armijo sufficient-decrease fraction").in_open(0.0, 0.5);
//       o.real("initial_step", &O::initial_step, "bound scale", "first trial step").above(0.0);
//       o.real("min_step", &O::min_step, "bound scale", "smallest step").above(0.0);
//       o.integer("max_iterations", &O::max_iterations, "maximum number of steps").at_least(1);
//       o.check("min_step", [](const O& v) { return v.min_step < v.initial_step; },
//               "must be smaller than initial_step", "use e.g. 1e-12");
//       return o;
//   }
//
// `specs()` gives the declarations for PluginInfo (the host validates the config against them
// before the plugin is created: types, ranges, choices, unknown keys), `read(set)` the filled
// struct: each member from its key, a key the set does not hold keeps the member's initializer
// (so plugin tests may give only some keys), then every check(); a failed check is a ConfigError
// naming the key, file and line. Ranges and checks are not repeated by read(): the host has
// applied the ranges, and the plugin reads values without testing them again.
//
// Declaring something inconsistent (a range on a boolean, a default outside its range or
// choices, a key declared twice) throws flexloc::Error "plugin bug: ..." when the plugin is
// described, so it shows when the library is loaded rather than on some user's config.
#pragma once

#include "flexloc/errors.hpp"
#include "flexloc/parameters.hpp"

#include <cstddef>
#include <functional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

namespace flexloc {

namespace options_detail {
/// Throws Error("plugin bug: ...") when `spec` is inconsistent (see Options): a range on a
/// boolean, string or transfer function, choices on a non-string, min > max, or a default (unless
/// `required`) that is missing or outside the range or choices. Defined in core.
void check_declaration(const ParameterSpec& spec, bool required);
/// Throws Error("plugin bug: ...") when `specs` declares a name twice.
void check_unique(const std::vector<ParameterSpec>& specs);
}  // namespace options_detail

template <class T>
class Options {
public:
    /// Returned by each declaration to refine it: `o.real(...).above(0.0).at_most(1.0);`.
    class Option {
    public:
        Option& at_least(double min) { return set_min(min, false); }  ///< value >= min
        Option& above(double min) { return set_min(min, true); }      ///< value > min
        Option& at_most(double max) { return set_max(max, false); }   ///< value <= max
        Option& below(double max) { return set_max(max, true); }      ///< value < max
        Option& in(double min, double max) { return at_least(min).at_most(max); }     ///< [min, max]
        Option& in_open(double min, double max) { return above(min).below(max); }     ///< (min, max)
        /// Strings: the allowed values (a config giving another gets a "did you mean").
        Option& one_of(std::vector<std::string> choices) {
            spec().choices = std::move(choices);
            return *this;
        }
        /// No default: the config must give the key (the member's initializer is not used).
        Option& required() {
            owner_.entries_[index_].required = true;
            return *this;
        }

    private:
        friend class Options;
        Option(Options& owner, std::size_t index) : owner_(owner), index_(index) {}
        ParameterSpec& spec() { return owner_.entries_[index_].spec; }
        Option& set_min(double min, bool exclusive) {
            spec().min = min;
            spec().min_exclusive = exclusive;
            return *this;
        }
        Option& set_max(double max, bool exclusive) {
            spec().max = max;
            spec().max_exclusive = exclusive;
            return *this;
        }
        Options& owner_;
        std::size_t index_;
    };

    Option real(std::string name, double T::*member, std::string unit, std::string description) {
        return add(std::move(name), ParamType::real, member, std::move(unit), std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.real(n); });
    }
    /// An int member: the config's 64-bit value must also fit in an int (ParameterSet::integer_as_int).
    Option integer(std::string name, int T::*member, std::string description) {
        return add(std::move(name), ParamType::integer, member, "", std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.integer_as_int(n); });
    }
    Option integer(std::string name, long long T::*member, std::string description) {
        return add(std::move(name), ParamType::integer, member, "", std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.integer(n); });
    }
    Option boolean(std::string name, bool T::*member, std::string description) {
        return add(std::move(name), ParamType::boolean, member, "", std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.boolean(n); });
    }
    /// A string member; `.one_of({...})` restricts it.
    Option string(std::string name, std::string T::*member, std::string description) {
        return add(std::move(name), ParamType::string, member, "", std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.string(n); });
    }
    /// A string key that selects a value of the member (an enum, a bool...): the config writes
    /// one of the names, the member gets the value paired with it; the default is the name of
    /// the member's initializer.
    template <class E>
    Option choice(std::string name, E T::*member, std::vector<std::pair<std::string, E>> values,
                  std::string description) {
        std::vector<std::string> names;
        for (const auto& entry : values) names.push_back(entry.first);
        Entry e;
        e.spec.name = std::move(name);
        e.spec.type = ParamType::string;
        e.spec.description = std::move(description);
        e.spec.choices = names;
        e.default_of = [member, values](const T& t) -> ParameterValue {
            for (const auto& [text, value] : values)
                if (value == t.*member) return text;
            return std::monostate{};  // no name for the initializer: check_declaration reports it
        };
        e.read = [member, values](T& t, const ParameterSet& s, const std::string& n) {
            const std::string& text = s.string(n);
            for (const auto& [candidate, value] : values)
                if (candidate == text) {
                    t.*member = value;
                    return;
                }
            // Only a set the host did not validate (a plugin's own test) gets here.
            throw s.error(n, "\"" + text + "\" is not one of its choices", "`flexloc plugins` lists them");
        };
        return push(std::move(e));
    }
    Option real_list(std::string name, std::vector<double> T::*member, std::string unit, std::string description) {
        return add(std::move(name), ParamType::real_list, member, std::move(unit), std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.real_list(n); });
    }
    Option transfer_function(std::string name, TransferFunction T::*member, std::string unit,
                             std::string description) {
        return add(std::move(name), ParamType::transfer_function, member, std::move(unit), std::move(description),
                   [](const ParameterSet& s, const std::string& n) { return s.transfer_function(n); });
    }

    /// Every option of `sub` as options of the member `member` (shared groups of keys, e.g. the
    /// layout keys of the constraint plugins); the defaults come from T's initializer of `member`.
    template <class S>
    Options& include(S T::*member, const Options<S>& sub) {
        for (const auto& s : sub.entries_) {
            Entry e;
            e.spec = s.spec;
            e.required = s.required;
            e.default_of = [member, of = s.default_of](const T& t) { return of(t.*member); };
            e.read = [member, read = s.read](T& t, const ParameterSet& set, const std::string& n) {
                read(t.*member, set, n);
            };
            push(std::move(e));
        }
        for (const auto& c : sub.checks_)
            checks_.push_back({c.key, [member, ok = c.ok](const T& t) { return ok(t.*member); }, c.problem, c.fix});
        return *this;
    }

    /// A check across options, made by read() after every member is filled: `ok(values)` false
    /// is `set.error(key, problem, fix)`, a ConfigError at the key's file and line.
    Options& check(std::string key, std::function<bool(const T&)> ok, std::string problem, std::string fix) {
        checks_.push_back({std::move(key), std::move(ok), std::move(problem), std::move(fix)});
        return *this;
    }

    /// The declarations, for PluginInfo::parameters (pair_parameters, disturbance_parameters).
    std::vector<ParameterSpec> specs() const {
        std::vector<ParameterSpec> out;
        const T defaults{};
        for (const Entry& e : entries_) {
            ParameterSpec spec = e.spec;
            if (!e.required) spec.default_value = e.default_of(defaults);
            options_detail::check_declaration(spec, e.required);
            out.push_back(std::move(spec));
        }
        options_detail::check_unique(out);
        return out;
    }

    /// The struct filled from a validated set (see the top of this header), checks made.
    T read(const ParameterSet& set) const {
        T values{};
        for (const Entry& e : entries_) {
            if (set.has(e.spec.name))
                e.read(values, set, e.spec.name);
            else if (e.required)
                throw set.error(e.spec.name, "required key is missing", "add it (`flexloc plugins` lists the keys)");
        }
        for (const Check& c : checks_)
            if (!c.ok(values)) throw set.error(c.key, c.problem, c.fix);
        return values;
    }

private:
    template <class S>
    friend class Options;

    struct Entry {
        ParameterSpec spec;  ///< without its default, which specs() takes from T{} by default_of
        bool required = false;
        std::function<ParameterValue(const T&)> default_of;
        std::function<void(T&, const ParameterSet&, const std::string&)> read;
    };
    struct Check {
        std::string key;
        std::function<bool(const T&)> ok;
        std::string problem, fix;
    };

    template <class M, class Get>
    Option add(std::string name, ParamType type, M T::*member, std::string unit, std::string description, Get get) {
        Entry e;
        e.spec.name = std::move(name);
        e.spec.type = type;
        e.spec.unit = std::move(unit);
        e.spec.description = std::move(description);
        e.default_of = [member](const T& t) -> ParameterValue {
            if constexpr (std::is_same_v<M, int>)
                return static_cast<long long>(t.*member);
            else
                return t.*member;
        };
        e.read = [member, get](T& t, const ParameterSet& s, const std::string& n) { t.*member = get(s, n); };
        return push(std::move(e));
    }

    Option push(Entry e) {
        entries_.push_back(std::move(e));
        return Option(*this, entries_.size() - 1);
    }

    std::vector<Entry> entries_;
    std::vector<Check> checks_;
};

}  // namespace flexloc
