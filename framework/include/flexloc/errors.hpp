// flexloc SDK: the error types a plugin may throw. The host turns each into a message and a
// non-zero exit code; an optimizer's line search treats a NumericalError as a rejected step.
#pragma once

#include <stdexcept>
#include <string>

namespace flexloc {

/// Where a configuration value came from (file and 1-based line; line 0 when unknown).
struct SourceLocation {
    std::string file;
    int line = 0;
    int column = 0;
};

/// Base of all flexloc errors.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A configuration problem: names the file, line and key, and says how to fix it.
class ConfigError : public Error {
public:
    ConfigError(SourceLocation where, std::string key, std::string problem, std::string fix);

    const SourceLocation& where() const { return where_; }
    const std::string& key() const { return key_; }
    const std::string& problem() const { return problem_; }
    const std::string& fix() const { return fix_; }

private:
    SourceLocation where_;
    std::string key_, problem_, fix_;
};

/// A numerical condition that failed (no stabilizing ARE solution, unstable closed loop, repeated
/// eigenvalues, infeasible gamma...). `condition` is a short identifier such as
/// "closed_loop_unstable"; the message says what failed and with which values.
class NumericalError : public Error {
public:
    NumericalError(std::string condition, const std::string& message)
        : Error(message), condition_(std::move(condition)) {}
    const std::string& condition() const { return condition_; }

private:
    std::string condition_;
};

/// A plugin that could not be found, loaded or created.
class PluginError : public Error {
public:
    using Error::Error;
};

}  // namespace flexloc
