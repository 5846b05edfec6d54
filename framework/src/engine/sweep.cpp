#include "engine/sweep.hpp"

#include "engine/files.hpp"

#include "flexloc/errors.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <fcntl.h>
#include <fstream>
#include <set>
#include <sstream>
#include <sys/file.h>
#include <unistd.h>

namespace flexloc::engine {

namespace fs = std::filesystem;

double GridAxis::value(int k) const {
    if (count <= 1) return start;
    if (k == count - 1) return stop;  // exactly the given end, whatever the rounding of the step
    // Weighted mean of the ends rather than start + k * step: symmetric in the ends and exact at
    // the midpoint, so round values such as 0.5 print as themselves.
    const double n = static_cast<double>(count - 1), kk = static_cast<double>(k);
    const double v = (start * (n - kk) + stop * kk) / n;
    // The grid means decimal values (0.05:0.95:91 holds 0.35): take the shortest 15-digit decimal
    // when it is within a few ulps, so 0.35 prints and reads back as 0.35, not 0.34999999999999998.
    const double decimal = std::strtod(fmt::format("{:.15g}", v).c_str(), nullptr);
    const double ulp = std::nextafter(std::abs(v), INFINITY) - std::abs(v);
    return std::abs(decimal - v) <= 4.0 * ulp ? decimal : v;
}

namespace {

double parse_number(const std::string& text, const std::string& spec, const char* what) {
    try {
        size_t used = 0;
        const double v = std::stod(text, &used);
        if (used != text.size() || !std::isfinite(v)) throw std::invalid_argument(text);
        return v;
    } catch (const std::exception&) {
        throw UsageError(fmt::format("--grid {}: {} '{}' is not a finite number (expected NAME=START:STOP:COUNT, e.g. x1=0.05:0.95:91)",
                                spec, what, text));
    }
}

}  // namespace

GridAxis parse_grid_axis(const std::string& spec, const std::vector<std::string>& variables) {
    const size_t eq = spec.find('=');
    if (eq == std::string::npos || eq == 0)
        throw UsageError(fmt::format("--grid {}: expected NAME=START:STOP:COUNT, e.g. x1=0.05:0.95:91", spec));
    GridAxis axis;
    const std::string name = spec.substr(0, eq);
    const std::string range = spec.substr(eq + 1);
    auto known = std::find(variables.begin(), variables.end(), name);
    if (known != variables.end()) {
        axis.index = static_cast<int>(known - variables.begin());
    } else if (name.size() > 1 && name[0] == 'x' && name.find_first_not_of("0123456789", 1) == std::string::npos) {
        // More digits than any design vector has entries: out of range without parsing (no overflow).
        const int position = name.size() > 7 ? 0 : std::stoi(name.substr(1));
        if (position < 1 || position > static_cast<int>(variables.size()))
            throw UsageError(fmt::format("--grid {}: {} is out of range, the case has {} design variables ({})", spec, name,
                                    variables.size(), fmt::join(variables, ", ")));
        axis.index = position - 1;
    } else {
        throw UsageError(fmt::format("--grid {}: unknown design variable '{}' (the case's variables: {}; or x1..x{})", spec, name,
                                fmt::join(variables, ", "), variables.size()));
    }
    axis.variable = variables[axis.index];
    std::vector<std::string> parts;
    std::stringstream ss(range);
    std::string part;
    while (std::getline(ss, part, ':')) parts.push_back(part);
    if (parts.size() != 3 || range.back() == ':')
        throw UsageError(fmt::format("--grid {}: expected START:STOP:COUNT after '=', e.g. {}=0.05:0.95:91", spec, name));
    axis.start = parse_number(parts[0], spec, "START");
    axis.stop = parse_number(parts[1], spec, "STOP");
    const double count = parse_number(parts[2], spec, "COUNT");
    if (count < 1 || count != std::floor(count) || count > 1e7)
        throw UsageError(fmt::format("--grid {}: COUNT '{}' must be a whole number of points, at least 1", spec, parts[2]));
    axis.count = static_cast<int>(count);
    if (axis.count == 1 && axis.start != axis.stop)
        throw UsageError(fmt::format("--grid {}: one point cannot span {} to {} (give COUNT >= 2 or START = STOP)", spec,
                                parts[0], parts[1]));
    return axis;
}

std::int64_t SweepGrid::size() const {
    std::int64_t n = 1;
    for (const GridAxis& a : axes) n *= a.count;
    return n;
}

Vec SweepGrid::point(std::int64_t index) const {
    Vec x = base;
    // Last axis fastest: peel the indices off from the back.
    for (size_t k = axes.size(); k-- > 0;) {
        const GridAxis& a = axes[k];
        x[a.index] = a.value(static_cast<int>(index % a.count));
        index /= a.count;
    }
    return x;
}

SweepGrid make_grid(const Case& c, const std::vector<std::string>& specs) {
    if (specs.empty()) throw UsageError("sweep: give at least one --grid NAME=START:STOP:COUNT");
    SweepGrid grid;
    grid.base = c.x0;
    std::set<int> seen;
    for (const std::string& spec : specs) {
        GridAxis axis = parse_grid_axis(spec, c.variables);
        if (!seen.insert(axis.index).second)
            throw UsageError(fmt::format("--grid {}: variable {} is already swept by another --grid", spec, axis.variable));
        const double lo = c.bounds.lower[axis.index], hi = c.bounds.upper[axis.index];
        for (double v : {axis.start, axis.stop})
            if (v < lo || v > hi)
                throw UsageError(fmt::format("--grid {}: {} = {} is outside the bounds [{}, {}] of {}", spec, axis.variable, v, lo, hi,
                                        axis.variable));
        grid.axes.push_back(axis);
    }
    if (grid.size() > (std::int64_t{1} << 40)) throw Error("sweep: the grid has more than 2^40 points");
    return grid;
}

std::string format_number(double v) {
    if (std::isnan(v)) return "nan";
    if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
    return fmt::format("{}", v);  // shortest text that reads back as the same double
}

std::string csv_field(const std::string& text) {
    if (text.find_first_of(",\"\r\n") == std::string::npos) return text;
    std::string quoted = "\"";
    for (const char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
    return quoted + "\"";
}

std::string sweep_header(const Case& c) {
    std::string h = "index";
    for (const std::string& v : c.variables) h += fmt::format(",{}", v);
    h += ",J,closed_loop_stable,stability_margin,gamma_min,gamma,max_violation,status,condition";
    return h;
}

SweepRow evaluate_sweep_point(const Case& c, const SweepGrid& grid, std::int64_t index) {
    const Vec x = grid.point(index);
    SweepRow row;
    row.index = index;
    std::string& line = row.line;
    line = fmt::format("{}", index);
    for (int i = 0; i < x.size(); ++i) line += fmt::format(",{}", format_number(x[i]));
    EvaluationRequest request;
    request.gradient = false;
    std::string condition;
    // Constraint violation (0 when feasible or without [[constraints]]): plots shade the infeasible region.
    const std::string violation = format_number(max_violation(c, x));
    try {
        const Evaluation ev = evaluate(c, x, request).evaluation;
        auto scalar = [&](const char* name) { return ev.scalars.count(name) ? format_number(ev.scalars.at(name)) : std::string(); };
        line += fmt::format(",{},{},{},{},{},{},ok,", format_number(ev.J), ev.closed_loop_stable ? 1 : 0,
                            format_number(ev.stability_margin), scalar("gamma_min"), scalar("gamma"), violation);
        return row;
    } catch (const NumericalError& e) {
        condition = e.condition();
    } catch (const std::exception&) {
        condition = "error";  // a range or plugin error: the point is recorded, the sweep goes on
    }
    // The condition is an identifier, but keep the CSV well-formed whatever a plugin reports.
    for (char& ch : condition)
        if (ch == ',' || ch == '"' || ch == '\n' || ch == '\r') ch = '_';
    line += ",,,,,," + violation + ",failed," + condition;
    return row;
}

SweepJournal::SweepJournal(fs::path dir, std::string identity) : dir_(std::move(dir)), identity_(std::move(identity)) {}

SweepJournal::~SweepJournal() {
    if (fd_ >= 0) ::close(fd_);
    if (lock_fd_ >= 0) ::close(lock_fd_);
}

std::map<std::int64_t, std::string> SweepJournal::open(bool resume) {
    fs::create_directories(dir_);
    // One writer per directory: a second sweep (or an orphaned MPI rank 0 of a killed mpirun)
    // appending to the same journal would interleave rows. The lock dies with its process.
    lock_fd_ = ::open((dir_ / "sweep.lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (lock_fd_ < 0 || ::flock(lock_fd_, LOCK_EX | LOCK_NB) != 0) {
        if (lock_fd_ >= 0) ::close(lock_fd_);
        lock_fd_ = -1;
        throw Error(fmt::format("sweep: another flexloc sweep is writing {} (wait for it to end, or use another -o)", dir_.string()));
    }
    try {
        return read_and_reopen(resume);
    } catch (...) {
        ::close(lock_fd_);  // a refused resume leaves the directory free
        lock_fd_ = -1;
        throw;
    }
}

std::map<std::int64_t, std::string> SweepJournal::read_and_reopen(bool resume) {
    std::map<std::int64_t, std::string> rows;
    const std::string tag = fmt::format("# flexloc sweep {:016x}", content_hash(identity_));
    const fs::path path = journal_path();
    std::string text;
    if (resume && fs::exists(csv_path()) && !fs::exists(path)) {
        // A finished sweep: its CSV holds every row (the journal is removed after it is written).
        std::ifstream in(csv_path(), std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        text = tag + "\n";
        const std::string csv = ss.str();
        const size_t first = csv.find('\n');
        if (first != std::string::npos) text += csv.substr(first + 1);
        if (std::ifstream ident(dir_ / "sweep.identity"); ident) {
            std::stringstream id;
            id << ident.rdbuf();
            if (id.str() != tag + "\n")
                throw Error(fmt::format("--resume: {} holds another sweep (different config or grid); use a new -o directory "
                                        "or drop --resume",
                                        dir_.string()));
        }
    } else if (resume && fs::exists(path)) {
        std::ifstream in(path, std::ios::binary);
        std::stringstream ss;
        ss << in.rdbuf();
        text = ss.str();
    }
    if (!text.empty()) {
        const size_t eol = text.find('\n');
        if (eol == std::string::npos || text.substr(0, eol) != tag)
            throw Error(fmt::format("--resume: {} was written for another sweep (different config or grid); use a new -o "
                                    "directory or drop --resume",
                                    path.string()));
        size_t pos = eol + 1;
        for (int line_number = 2; pos < text.size(); ++line_number) {
            const size_t end = text.find('\n', pos);
            if (end == std::string::npos) break;  // torn by an interruption: recomputed
            const std::string line = text.substr(pos, end - pos);
            std::int64_t index = -1;
            const char* first = line.data();
            const char* last = line.data() + line.size();
            const auto [after, ec] = std::from_chars(first, last, index);
            if (ec != std::errc() || after == first || after == last || *after != ',' || index < 0)
                throw Error(fmt::format("--resume: line {} of {} is not a sweep row (\"{}\"): the file was edited or "
                                        "damaged; delete it to start the sweep again, or drop --resume",
                                        line_number, path.string(), line.size() > 60 ? line.substr(0, 60) + "..." : line));
            rows[index] = line;
            pos = end + 1;
        }
    }
    fs::create_directories(dir_);
    write_text_atomic(dir_ / "sweep.identity", tag + "\n");
    // Rewrite the journal with the complete lines only, so appends never follow a torn line.
    std::string kept = tag + "\n";
    for (const auto& [index, line] : rows) kept += line + "\n";
    write_text_atomic(path, kept);
    fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
    if (fd_ < 0) throw Error(fmt::format("cannot open {}: {}", path.string(), std::strerror(errno)));
    return rows;
}

void SweepJournal::append(const std::vector<SweepRow>& rows) {
    if (rows.empty()) return;
    std::string text;
    for (const SweepRow& r : rows) text += r.line + "\n";
    // One write per batch: an interruption leaves at most one torn line, which resume drops.
    write_all(fd_, text, journal_path());
}

void SweepJournal::finish(const std::string& header, const std::map<std::int64_t, std::string>& rows, std::int64_t grid_size) {
    if (!rows.empty() && rows.rbegin()->first >= grid_size)
        throw Error(fmt::format("sweep: {} holds row {} of a grid of {} points: the file was edited or damaged; delete "
                                "it to start the sweep again",
                                journal_path().string(), rows.rbegin()->first, grid_size));
    if (static_cast<std::int64_t>(rows.size()) != grid_size)
        throw Error(fmt::format("sweep: {} of {} points finished", rows.size(), grid_size));
    std::string text = header + "\n";
    for (const auto& [index, line] : rows) text += line + "\n";
    write_text_atomic(csv_path(), text);
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
    fs::remove(journal_path());
}

}  // namespace flexloc::engine
