// The ELF layout check that keeps a truncated plugin file away from dlopen (issue 14, item 1).
#include "engine/elf_check.hpp"
#include "flexloc/engine/plugin_host.hpp"

#include <gtest/gtest.h>

#include <elf.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>
#include <vector>

using flexloc::engine::elf_layout_problem;
using flexloc::engine::PluginHost;

namespace {

namespace fs = std::filesystem;

const std::string kGoodLibrary =
    std::string(FLEXLOC_BINARY_DIR) + "/tests/fixtures/plugins/libflexloc_fixture_good_structure.so";

std::vector<char> read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A fresh directory per test under the system temporary directory.
class ElfCheck : public ::testing::Test {
protected:
    void SetUp() override {
        dir_ = fs::temp_directory_path() /
               ("flexloc_elf_" + std::to_string(::getpid()) + "_" +
                ::testing::UnitTest::GetInstance()->current_test_info()->name());
        fs::remove_all(dir_);
        fs::create_directories(dir_);
        library_ = read_bytes(kGoodLibrary);
        ASSERT_GT(library_.size(), 20000u) << "the fixture library should be larger than the truncation sizes";
    }
    void TearDown() override { fs::remove_all(dir_); }

    std::string write(const std::string& name, const std::vector<char>& bytes) const {
        const std::string path = (dir_ / name).string();
        std::ofstream(path, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        return path;
    }
    std::string truncated_copy(std::size_t size, const std::string& name = "libtruncated.so") const {
        return write(name, std::vector<char>(library_.begin(), library_.begin() + static_cast<long>(size)));
    }

    fs::path dir_;
    std::vector<char> library_;
};

TEST_F(ElfCheck, AcceptsAnIntactLibrary) {
    EXPECT_EQ(elf_layout_problem(kGoodLibrary), std::nullopt);
    EXPECT_EQ(elf_layout_problem(write("libcopy.so", library_)), std::nullopt);
}

TEST_F(ElfCheck, RefusesEveryTruncationTheIssueFound) {
    // The sizes of issue 14 (each one SIGBUS in dlopen before the check), half the file, and one
    // byte short: the last loadable segment or the section headers then lie past the end.
    for (std::size_t size : {std::size_t{1000}, std::size_t{4096}, std::size_t{5000}, std::size_t{20000},
                             library_.size() / 2, library_.size() - 1}) {
        const auto problem = elf_layout_problem(truncated_copy(size));
        ASSERT_TRUE(problem.has_value()) << size << " bytes";
        EXPECT_NE(problem->find("truncated"), std::string::npos) << *problem;
        EXPECT_NE(problem->find(std::to_string(size) + " bytes"), std::string::npos) << *problem;
    }
}

TEST_F(ElfCheck, NamesFilesThatAreNotSharedLibraries) {
    EXPECT_NE(elf_layout_problem(truncated_copy(10))->find("shorter than an ELF header"), std::string::npos);
    EXPECT_NE(elf_layout_problem(write("libtext.so", {'h', 'e', 'l', 'l', 'o'}))->find("shorter than an ELF header"),
              std::string::npos);
    std::vector<char> not_elf(4096, 'x');
    EXPECT_NE(elf_layout_problem(write("libjunk.so", not_elf))->find("not an ELF file"), std::string::npos);
    EXPECT_NE(elf_layout_problem((dir_ / "missing.so").string())->find("cannot open"), std::string::npos);
    EXPECT_NE(elf_layout_problem(dir_.string())->find("not a regular file"), std::string::npos);

    // An executable-type ELF (ET_EXEC) and a header whose program header table points past the end.
    std::vector<char> exec = library_;
    reinterpret_cast<Elf64_Ehdr*>(exec.data())->e_type = ET_EXEC;
    EXPECT_NE(elf_layout_problem(write("libexec.so", exec))->find("not a shared object"), std::string::npos);
    std::vector<char> far = library_;
    reinterpret_cast<Elf64_Ehdr*>(far.data())->e_phoff = ~Elf64_Off{0} - 8;  // offset + size overflows
    EXPECT_NE(elf_layout_problem(write("libfar.so", far))->find("program header table"), std::string::npos);
}

TEST_F(ElfCheck, PluginHostSkipsATruncatedLibraryAndLoadsTheRest) {
    const std::string truncated = truncated_copy(5000, "libflexloc_truncated.so");
    write("libflexloc_good.so", library_);
    const PluginHost host({dir_.string()});
    ASSERT_EQ(host.failures().size(), 1u);
    EXPECT_EQ(host.failures()[0].path, truncated);
    EXPECT_EQ(host.failures()[0].symbol, "elf");
    EXPECT_NE(host.failures()[0].reason.find("truncated"), std::string::npos);
    ASSERT_EQ(host.plugins().size(), 1u);  // the intact copy still loads
}

}  // namespace
