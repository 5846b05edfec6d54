// The ELF reader of the plugin host: the layout check that keeps a truncated plugin file away
// from dlopen (issue 14, item 1), and the section lookup the ABI tag is read with.
#include "engine/elf_file.hpp"
#include "flexloc/engine/plugin_host.hpp"

#include <gtest/gtest.h>

#include <elf.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <unistd.h>
#include <vector>

using flexloc::engine::ElfFile;
using flexloc::engine::ElfSection;
using flexloc::engine::PluginHost;

namespace {

namespace fs = std::filesystem;

// What the reader says is wrong with the file at `path` (nullopt: nothing).
std::optional<std::string> layout_problem(const std::string& path) { return ElfFile(path).layout_problem(); }

const std::string kGoodLibrary =
    std::string(FLEXLOC_BINARY_DIR) + "/tests/fixtures/plugins/libflexloc_fixture_good_structure.so";

std::vector<char> read_bytes(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A fresh directory per test under the system temporary directory.
class ElfReader : public ::testing::Test {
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

TEST_F(ElfReader, AcceptsAnIntactLibrary) {
    EXPECT_EQ(layout_problem(kGoodLibrary), std::nullopt);
    EXPECT_EQ(layout_problem(write("libcopy.so", library_)), std::nullopt);
}

TEST_F(ElfReader, RefusesEveryTruncationTheIssueFound) {
    // The sizes of issue 14 (each one SIGBUS in dlopen before the check), half the file, and one
    // byte short: the last loadable segment or the section headers then lie past the end.
    for (std::size_t size : {std::size_t{1000}, std::size_t{4096}, std::size_t{5000}, std::size_t{20000},
                             library_.size() / 2, library_.size() - 1}) {
        const auto problem = layout_problem(truncated_copy(size));
        ASSERT_TRUE(problem.has_value()) << size << " bytes";
        EXPECT_NE(problem->find("truncated"), std::string::npos) << *problem;
        EXPECT_NE(problem->find(std::to_string(size) + " bytes"), std::string::npos) << *problem;
    }
}

TEST_F(ElfReader, NamesFilesThatAreNotSharedLibraries) {
    EXPECT_NE(layout_problem(truncated_copy(10))->find("shorter than an ELF header"), std::string::npos);
    EXPECT_NE(layout_problem(write("libtext.so", {'h', 'e', 'l', 'l', 'o'}))->find("shorter than an ELF header"),
              std::string::npos);
    std::vector<char> not_elf(4096, 'x');
    EXPECT_NE(layout_problem(write("libjunk.so", not_elf))->find("not an ELF file"), std::string::npos);
    EXPECT_NE(layout_problem((dir_ / "missing.so").string())->find("cannot open"), std::string::npos);
    EXPECT_NE(layout_problem(dir_.string())->find("not a regular file"), std::string::npos);

    // An executable-type ELF (ET_EXEC) and a header whose program header table points past the end.
    std::vector<char> exec = library_;
    reinterpret_cast<Elf64_Ehdr*>(exec.data())->e_type = ET_EXEC;
    EXPECT_NE(layout_problem(write("libexec.so", exec))->find("not a shared object"), std::string::npos);
    std::vector<char> far = library_;
    reinterpret_cast<Elf64_Ehdr*>(far.data())->e_phoff = ~Elf64_Off{0} - 8;  // offset + size overflows
    EXPECT_NE(layout_problem(write("libfar.so", far))->find("program header table"), std::string::npos);
}

TEST_F(ElfReader, ReadsASectionByName) {
    const ElfFile good(kGoodLibrary);
    ASSERT_EQ(good.layout_problem(), std::nullopt);
    const ElfSection tag = good.section(".flexloc_abi", 4096);
    ASSERT_EQ(tag.status, ElfSection::Status::found) << tag.detail;
    EXPECT_EQ(tag.contents.rfind("sdk=", 0), 0u) << tag.contents;
    const ElfSection missing = good.section(".no_such_section", 4096);
    EXPECT_EQ(missing.status, ElfSection::Status::absent);
    EXPECT_EQ(missing.detail, "no .no_such_section section");
    // A prefix of a section's name is another name.
    EXPECT_EQ(good.section(".flexloc", 4096).status, ElfSection::Status::absent);
    const ElfSection large = good.section(".flexloc_abi", 4);
    EXPECT_EQ(large.status, ElfSection::Status::malformed);
    EXPECT_NE(large.detail.find("malformed"), std::string::npos) << large.detail;

    // A section name table index past the table, and no section table at all.
    std::vector<char> bad_names = library_;
    reinterpret_cast<Elf64_Ehdr*>(bad_names.data())->e_shstrndx = reinterpret_cast<Elf64_Ehdr*>(bad_names.data())->e_shnum;
    const ElfFile names(write("libnames.so", bad_names));
    ASSERT_EQ(names.layout_problem(), std::nullopt);  // dlopen does not need sections
    EXPECT_EQ(names.section(".flexloc_abi", 4096).status, ElfSection::Status::malformed);
    std::vector<char> no_table = library_;
    reinterpret_cast<Elf64_Ehdr*>(no_table.data())->e_shoff = 0;
    reinterpret_cast<Elf64_Ehdr*>(no_table.data())->e_shnum = 0;
    const ElfFile stripped(write("libstripped.so", no_table));
    ASSERT_EQ(stripped.layout_problem(), std::nullopt);
    EXPECT_EQ(stripped.section(".flexloc_abi", 4096).detail, "no section table");

    // A file that fails the layout check has no sections; the problem is the detail.
    const ElfFile truncated(truncated_copy(5000));
    ASSERT_TRUE(truncated.layout_problem().has_value());
    EXPECT_EQ(truncated.section(".flexloc_abi", 4096).detail, *truncated.layout_problem());
}

TEST_F(ElfReader, PluginHostSkipsATruncatedLibraryAndLoadsTheRest) {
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
