#include "flexloc/engine/plugin_host.hpp"
#include "engine/plugin_abi.hpp"

#include <gtest/gtest.h>

#include <dlfcn.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>

using flexloc::ConfigError;
using flexloc::engine::LoadFailure;
using flexloc::PluginError;
using flexloc::PluginKind;
using flexloc::engine::PluginHost;

namespace {

namespace fs = std::filesystem;

const std::string kFixtures = std::string(FLEXLOC_BINARY_DIR) + "/tests/fixtures/plugins";
const std::string kExtra = std::string(FLEXLOC_BINARY_DIR) + "/tests/fixtures/extra";
const std::string kAbi = std::string(FLEXLOC_BINARY_DIR) + "/tests/fixtures/abi";

std::string fixture(const std::string& name, const std::string& dir = kFixtures) {
    return dir + "/libflexloc_fixture_" + name + ".so";
}

const LoadFailure* failure_for(const PluginHost& host, const std::string& path) {
    for (const auto& failure : host.failures())
        if (failure.path == path) return &failure;
    return nullptr;
}

// True while the library is mapped in this process (RTLD_NOLOAD does not load it).
bool is_loaded(const std::string& path) {
    void* handle = ::dlopen(path.c_str(), RTLD_NOW | RTLD_NOLOAD);
    if (!handle) return false;
    ::dlclose(handle);
    return true;
}

flexloc::StructureSetup beam_setup(double length, std::vector<double> positions) {
    flexloc::StructureSetup setup;
    setup.structure = flexloc::ParameterSet("structure", {"run.toml", 1, 1});
    setup.structure.set("length", length);
    for (std::size_t i = 0; i < positions.size(); ++i) {
        flexloc::ParameterSet pair("actuator[" + std::to_string(i + 1) + "]", {"run.toml", 0, 0});
        pair.set("position", positions[i]);
        setup.pairs.push_back(pair);
    }
    return setup;
}

std::string message_of(const std::function<void()>& f) {
    try {
        f();
    } catch (const PluginError& e) {
        return e.what();
    }
    ADD_FAILURE() << "expected a PluginError";
    return "";
}

}  // namespace

TEST(PluginHost, GoodPluginsLoadSortedByKindThenName) {
    const PluginHost host({kFixtures});
    const auto plugins = host.plugins();
    ASSERT_EQ(plugins.size(), 2u);
    EXPECT_EQ(plugins[0].name, "fixture_beam");
    EXPECT_EQ(plugins[0].kind, PluginKind::structure);
    EXPECT_EQ(plugins[0].parameters.at(0).name, "length");
    EXPECT_EQ(plugins[0].pair_parameters.at(0).name, "position");
    EXPECT_EQ(plugins[1].name, "fixture_controller");
    EXPECT_EQ(plugins[1].kind, PluginKind::controller);
    EXPECT_EQ(host.library_path("fixture_beam", PluginKind::structure), fixture("good_structure"));
    EXPECT_EQ(host.find("fixture_controller", PluginKind::controller).info.description, "test fixture controller");
}

TEST(PluginHost, CreatesWorkingObjects) {
    const PluginHost host({kFixtures});
    const auto beam = host.create_structure("fixture_beam", beam_setup(2.0, {0.25, 0.75}));
    ASSERT_TRUE(beam);
    EXPECT_EQ(beam->design_variables(), (std::vector<std::string>{"pair1.x", "pair2.x"}));
    EXPECT_DOUBLE_EQ(beam->design_bounds().upper[1], 2.0);
    EXPECT_DOUBLE_EQ(beam->initial_design()[0], 0.25);
    const auto plant = beam->modal_plant(beam->initial_design(), false);
    EXPECT_EQ(plant.modes(), 2);

    flexloc::ParameterSet parameters("controller", {"run.toml", 5, 1});
    parameters.set("gain", 3.5);
    const auto controller = host.create_controller("fixture_controller", parameters);
    ASSERT_TRUE(controller);
    const flexloc::ModalPlant modal;
    const flexloc::GeneralizedPlant generalized;
    EXPECT_DOUBLE_EQ(controller->evaluate({modal, generalized}, {}).J, 3.5);
}

TEST(PluginHost, EachBrokenLibraryIsAFailureAndTheGoodOnesStillLoad) {
    const PluginHost host({kFixtures});
    EXPECT_NO_THROW(host.find("fixture_beam", PluginKind::structure));
    EXPECT_NO_THROW(host.find("fixture_controller", PluginKind::controller));
    EXPECT_EQ(host.failures().size(), 6u);

    struct Expected {
        std::string library, symbol, reason_part;
    };
    const std::vector<Expected> expected = {
        {"wrong_abi", "flexloc_abi_tag", "ABI mismatch: SDK version differs (plugin '1.0', this flexloc '" FLEXLOC_SDK_VERSION "')"},
        {"no_symbols", "flexloc_abi_tag", "not a flexloc plugin: no .flexloc_abi section"},
        {"no_descriptor", "flexloc_plugin", "undefined symbol: flexloc_plugin"},
        {"throwing_descriptor", "flexloc_plugin", "fixture describe failed on purpose"},
        {"undefined_symbol", "dlopen", "undefined symbol: fixture_symbol_nobody_defines"},
        {"missing_factory", "flexloc_plugin", "controller plugin 'fixture_no_factory' does not set create_controller"},
    };
    for (const auto& e : expected) {
        const LoadFailure* failure = failure_for(host, fixture(e.library));
        ASSERT_NE(failure, nullptr) << e.library;
        EXPECT_EQ(failure->symbol, e.symbol) << e.library;
        EXPECT_NE(failure->reason.find(e.reason_part), std::string::npos) << e.library << ": " << failure->reason;
    }
    // The ABI mismatch names every part that differs, with the host's value.
    const std::string& wrong = failure_for(host, fixture("wrong_abi"))->reason;
    for (const std::string part : {"SDK headers (hash of include/flexloc/*.hpp) differs (plugin '0000000000000000', "
                                   "this flexloc '" FLEXLOC_SDK_HEADERS_HASH "')",
                                   "compiler differs (plugin 'some other compiler'",
                                   "C++ standard library ABI (_GLIBCXX_USE_CXX11_ABI) differs (plugin 'libstdc++ cxx11abi=0'",
                                   "Eigen version differs (plugin '3.3.7'"})
        EXPECT_NE(wrong.find(part), std::string::npos) << part << " in " << wrong;
}

TEST(PluginHost, FileThatIsNotALibrary) {
    const fs::path dir = fs::temp_directory_path() / ("flexloc_test_host_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string garbage = (dir / "libgarbage.so").string();
    std::ofstream(garbage) << "this is not an ELF file\n";
    std::ofstream((dir / "readme.txt").string()) << "ignored: not a .so\n";
    const PluginHost host({dir.string(), kFixtures});
    const LoadFailure* failure = failure_for(host, garbage);
    ASSERT_NE(failure, nullptr);
    // Refused by the ELF layout check before dlopen is tried (engine/elf_file).
    EXPECT_EQ(failure->symbol, "elf");
    EXPECT_NE(failure->reason.find("ELF header"), std::string::npos) << failure->reason;
    EXPECT_EQ(host.failures().size(), 7u);  // the fixture failures plus this one; readme.txt not tried
    EXPECT_EQ(host.plugins().size(), 2u);
    fs::remove_all(dir);
}

TEST(PluginHost, DuplicateNameKeepsTheFirst) {
    const PluginHost host({kFixtures, kExtra});
    const LoadFailure* failure = failure_for(host, fixture("duplicate_structure", kExtra));
    ASSERT_NE(failure, nullptr);
    EXPECT_EQ(failure->symbol, "flexloc_plugin");
    EXPECT_NE(failure->reason.find("duplicate plugin: a structure plugin named 'fixture_beam' is already loaded from " +
                                   fixture("good_structure")),
              std::string::npos)
        << failure->reason;
    EXPECT_EQ(host.library_path("fixture_beam", PluginKind::structure), fixture("good_structure"));
}

TEST(PluginHost, DirectoryListedTwiceLoadsOnce) {
    const PluginHost host({kFixtures, kFixtures + "/."});
    EXPECT_EQ(host.plugins().size(), 2u);
    EXPECT_EQ(host.failures().size(), 6u);
}

TEST(PluginHost, MissingDirectoryIsSkipped) {
    const PluginHost host({"/nonexistent/flexloc/plugins"});
    EXPECT_TRUE(host.plugins().empty());
    EXPECT_TRUE(host.failures().empty());
    const std::string message = message_of([&] { host.find("beam_modal", PluginKind::structure); });
    EXPECT_EQ(message,
              "no structure plugin named 'beam_modal'; available: none; searched /nonexistent/flexloc/plugins");
}

TEST(PluginHost, PathThatIsNotADirectoryIsAFailure) {
    const std::string file = fixture("good_structure");
    const PluginHost host({file, kFixtures});
    const LoadFailure* failure = failure_for(host, file);
    ASSERT_NE(failure, nullptr);
    EXPECT_EQ(failure->symbol, "opendir");
    EXPECT_NE(failure->reason.find("Not a directory"), std::string::npos) << failure->reason;
    EXPECT_EQ(host.plugins().size(), 2u);
}

TEST(PluginHost, FindErrorListsAvailableAndFailures) {
    const PluginHost host({kFixtures});
    const std::string message = message_of([&] { host.find("coprime", PluginKind::controller); });
    EXPECT_EQ(message.rfind("no controller plugin named 'coprime'; available: fixture_controller; 6 libraries failed "
                            "to load:",
                            0),
              0u)
        << message;
    EXPECT_NE(message.find(fixture("wrong_abi") + " (flexloc_abi_tag): ABI mismatch"), std::string::npos) << message;
    EXPECT_NE(message.find("fixture describe failed on purpose"), std::string::npos) << message;

    const std::string typo = message_of([&] { host.find("fixture_controler", PluginKind::controller); });
    EXPECT_NE(typo.find("available: fixture_controller (did you mean 'fixture_controller'?);"), std::string::npos)
        << typo;

    const std::string wrong_kind = message_of([&] { host.create_controller("fixture_beam", {}); });
    EXPECT_NE(wrong_kind.find("('fixture_beam' is a structure plugin)"), std::string::npos) << wrong_kind;
}

TEST(PluginHost, ObjectsKeepTheirLibraryLoaded) {
    // while_used: the library may go as soon as nothing needs it, so what keeps it here is the
    // object. Other tests load the fixture for the process lifetime, so this one loads a private
    // copy (a different file is a different library to the dynamic loader).
    const fs::path dir = fs::temp_directory_path() / ("flexloc_test_lifetime_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string path = (dir / "libcopy_of_good_structure.so").string();
    fs::copy_file(fixture("good_structure"), path, fs::copy_options::overwrite_existing);
    ASSERT_FALSE(is_loaded(path));
    std::shared_ptr<flexloc::StructureModel> beam;
    {
        const PluginHost host({dir.string()}, flexloc::engine::LibraryLifetime::while_used);
        ASSERT_EQ(host.library_path("fixture_beam", PluginKind::structure), path);
        ASSERT_TRUE(is_loaded(path));
        beam = host.create_structure("fixture_beam", beam_setup(1.0, {0.1, 0.2, 0.3}));
    }
    // The host is gone; the object's code (virtual calls, its destructor) still runs.
    ASSERT_TRUE(is_loaded(path));
    EXPECT_EQ(beam->design_variables().size(), 3u);
    EXPECT_EQ(beam->modal_plant(beam->initial_design(), false).modes(), 3);
    beam.reset();
    // The last reference released the library.
    EXPECT_FALSE(is_loaded(path));
    fs::remove_all(dir);
}

TEST(PluginHost, LibrariesStayLoadedByDefault) {
    const std::string path = fixture("good_structure");
    {
        const PluginHost host({kFixtures});
        host.create_structure("fixture_beam", beam_setup(1.0, {0.5})).reset();
    }
    EXPECT_TRUE(is_loaded(path));
}

TEST(PluginHost, FactoryConfigErrorReachesTheCallerUnchanged) {
    const PluginHost host({kFixtures});
    flexloc::ParameterSet parameters("controller", {"run.toml", 5, 1});
    parameters.set("gain", -1.0, flexloc::SourceLocation{"run.toml", 7, 1});
    try {
        (void)host.create_controller("fixture_controller", parameters);
        FAIL() << "expected a ConfigError";
    } catch (const ConfigError& e) {
        EXPECT_EQ(e.key(), "controller.gain");
        EXPECT_EQ(e.where().line, 7);
        EXPECT_EQ(std::string(e.what()), "run.toml:7: controller.gain: negative gain (fix: use gain >= 0)");
    }
}

TEST(PluginHost, PluginExceptionOutlivesHostAndObjects) {
    // The usual error path: a command owns the host, a plugin throws, the handler runs after the
    // host (and every object) was destroyed during unwinding. The exception object was made by
    // plugin code (its vtable lives in the library), so the library must still be mapped here.
    flexloc::ParameterSet parameters("controller", {"run.toml", 5, 1});
    parameters.set("gain", -2.0, flexloc::SourceLocation{"run.toml", 9, 1});
    try {
        const PluginHost host({kFixtures});
        (void)host.create_controller("fixture_controller", parameters);
        FAIL() << "expected a ConfigError";
    } catch (const ConfigError& e) {
        EXPECT_EQ(std::string(e.what()), "run.toml:9: controller.gain: negative gain (fix: use gain >= 0)");
    }
    EXPECT_TRUE(is_loaded(fixture("good_controller")));
}

TEST(PluginHost, DefaultDirectoriesHonourPluginPath) {
    ::setenv("FLEXLOC_PLUGIN_PATH", ("/nonexistent/a::" + kExtra + ":").c_str(), 1);
    const auto directories = PluginHost::default_directories("/opt/flexloc/bin/flexloc");
    ASSERT_EQ(directories.size(), 3u);
    EXPECT_EQ(directories[0], "/opt/flexloc/lib/flexloc/plugins");
    EXPECT_EQ(directories[1], "/nonexistent/a");
    EXPECT_EQ(directories[2], kExtra);

    // Plugins in a FLEXLOC_PLUGIN_PATH directory are found.
    const PluginHost host(PluginHost::default_directories("/opt/flexloc/bin/flexloc"));
    EXPECT_EQ(host.library_path("fixture_beam", PluginKind::structure), fixture("duplicate_structure", kExtra));
    ::unsetenv("FLEXLOC_PLUGIN_PATH");
    EXPECT_EQ(PluginHost::default_directories("/opt/flexloc/bin/flexloc").size(), 1u);
}

TEST(PluginHost, RelativeExecutableUsesProcSelfExe) {
    ::unsetenv("FLEXLOC_PLUGIN_PATH");
    const fs::path self = fs::canonical("/proc/self/exe");
    const std::string expected = (self.parent_path().parent_path() / "lib" / "flexloc" / "plugins").string();
    EXPECT_EQ(PluginHost::default_directories("framework_test_plugin_host").at(0), expected);
    EXPECT_EQ(PluginHost::default_directories("./tests/x").at(0), expected);
    EXPECT_EQ(PluginHost::default_directories("").at(0), expected);
}

TEST(PluginAbi, HostTagHasEveryPart) {
    const std::string tag = flexloc::engine::host_abi_tag();
    EXPECT_EQ(tag.rfind("sdk=" FLEXLOC_SDK_VERSION ";headers=" FLEXLOC_SDK_HEADERS_HASH ";compiler=gcc ", 0), 0u) << tag;
    EXPECT_NE(tag.find(";stdlib=libstdc++ cxx11abi=1;eigen=3.4."), std::string::npos) << tag;
    // Eigen's allocation alignment is pinned in flexloc::core's interface (framework/CMakeLists.txt).
    EXPECT_NE(tag.find(";eigen_align=16"), std::string::npos) << tag;
    EXPECT_EQ(std::string(FLEXLOC_SDK_HEADERS_HASH).size(), 16u);
}

TEST(PluginAbi, TagIsReadFromTheFileWithoutLoadingIt) {
    using Status = flexloc::engine::AbiTagRead::Status;
    const std::string path = fixture("good_structure");
    const auto good = flexloc::engine::read_abi_tag(path);
    EXPECT_EQ(good.status, Status::tag) << good.detail;
    EXPECT_EQ(good.tag, flexloc::engine::host_abi_tag());

    const auto plain = flexloc::engine::read_abi_tag(fixture("no_symbols"));
    EXPECT_EQ(plain.status, Status::no_tag);
    EXPECT_EQ(plain.detail, "no .flexloc_abi section");

    const fs::path dir = fs::temp_directory_path() / ("flexloc_test_abi_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    std::ofstream((dir / "text.so").string()) << "not an ELF file at all\n";
    const auto text = flexloc::engine::read_abi_tag((dir / "text.so").string());
    EXPECT_EQ(text.status, Status::not_loadable);
    EXPECT_EQ(text.detail, "not a shared library: 23 bytes, shorter than an ELF header (64 bytes)");
    // A truncated copy of a real plugin: the section table lies beyond the end of the file.
    {
        std::ifstream in(path, std::ios::binary);
        std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
        std::ofstream((dir / "truncated.so").string(), std::ios::binary) << bytes.substr(0, bytes.size() / 2);
    }
    const auto truncated = flexloc::engine::read_abi_tag((dir / "truncated.so").string());
    EXPECT_EQ(truncated.status, Status::not_loadable);
    EXPECT_NE(truncated.detail.find("truncated: the "), std::string::npos) << truncated.detail;
    EXPECT_EQ(flexloc::engine::read_abi_tag((dir / "missing.so").string()).detail, "cannot open it: No such file or directory");
    fs::remove_all(dir);
}

TEST(PluginAbi, DifferencesArePerPart) {
    using flexloc::engine::abi_differences;
    EXPECT_TRUE(abi_differences("sdk=2.0;eigen=3.4.0", "sdk=2.0;eigen=3.4.0").empty());
    const auto d = abi_differences("sdk=2.0;eigen=3.3.9;extra=1", "sdk=2.0;headers=ab;eigen=3.4.0");
    ASSERT_EQ(d.size(), 3u);
    EXPECT_EQ(d[0].key, "headers");
    EXPECT_EQ(d[0].plugin, "(missing)");
    EXPECT_EQ(d[1].key, "eigen");
    EXPECT_EQ(d[1].what, "Eigen version");
    EXPECT_EQ(d[1].plugin, "3.3.9");
    EXPECT_EQ(d[1].host, "3.4.0");
    EXPECT_EQ(d[2].key, "extra");
    EXPECT_EQ(d[2].host, "(missing)");
    // An SDK 1 style tag without key=value parts still differs.
    EXPECT_FALSE(abi_differences("flexloc-sdk-1;12.2.0;cxx11abi=1", "sdk=2.0").empty());
}

TEST(PluginAbi, StaleSdkOtherLibraryAbiAndEigenAlignmentAreRefusedBeforeLoading) {
    // Every fixture here aborts in a static constructor: loading them would end this test.
    const PluginHost host({kAbi});
    EXPECT_TRUE(host.plugins().empty());
    ASSERT_EQ(host.failures().size(), 3u);

    const std::string stale = kAbi + "/libflexloc_fixture_stale_sdk.so";
    const LoadFailure* stale_failure = failure_for(host, stale);
    ASSERT_NE(stale_failure, nullptr);
    EXPECT_EQ(stale_failure->symbol, "flexloc_abi_tag");
    EXPECT_NE(stale_failure->reason.find("ABI mismatch: SDK headers (hash of include/flexloc/*.hpp) differs (plugin '"),
              std::string::npos)
        << stale_failure->reason;
    EXPECT_NE(stale_failure->reason.find("this flexloc '" FLEXLOC_SDK_HEADERS_HASH "')"), std::string::npos);
    EXPECT_EQ(stale_failure->reason.find("compiler differs"), std::string::npos) << stale_failure->reason;
    EXPECT_NE(stale_failure->reason.find("rebuild the plugin against this flexloc's SDK"), std::string::npos);
    EXPECT_FALSE(is_loaded(stale));

    const std::string cxx03 = kAbi + "/libflexloc_fixture_cxx03_abi.so";
    const LoadFailure* cxx03_failure = failure_for(host, cxx03);
    ASSERT_NE(cxx03_failure, nullptr);
    EXPECT_EQ(cxx03_failure->symbol, "flexloc_abi_tag");
    EXPECT_NE(cxx03_failure->reason.find("ABI mismatch: C++ standard library ABI (_GLIBCXX_USE_CXX11_ABI) differs "
                                         "(plugin 'libstdc++ cxx11abi=0', this flexloc 'libstdc++ cxx11abi=1')"),
              std::string::npos)
        << cxx03_failure->reason;
    EXPECT_EQ(cxx03_failure->reason.find("SDK headers"), std::string::npos) << cxx03_failure->reason;
    EXPECT_FALSE(is_loaded(cxx03));

    // Built with AVX and Eigen's own alignment (32): it would free the host's matrices wrongly.
    const std::string align32 = kAbi + "/libflexloc_fixture_eigen_align_32.so";
    const LoadFailure* align_failure = failure_for(host, align32);
    ASSERT_NE(align_failure, nullptr);
    EXPECT_NE(align_failure->reason.find("ABI mismatch: Eigen's allocation alignment (EIGEN_MAX_ALIGN_BYTES; "
                                         "find_package(flexloc) sets it) differs (plugin '32', this flexloc '16')"),
              std::string::npos)
        << align_failure->reason;
    EXPECT_FALSE(is_loaded(align32));
}
