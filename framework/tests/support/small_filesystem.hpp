// Test helper: a small file system of a test's own, to see what writers do when the disk is full.
//
// The test process moves into a private mount namespace (as root; otherwise inside an
// unprivileged user namespace) and mounts a tmpfs there. Nothing is visible outside the process
// and its children (commands a test runs see the same mounts), and the mounts go away with it.
#pragma once

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <sched.h>
#include <sys/mount.h>
#include <unistd.h>

namespace flexloc::testing {

namespace detail {

inline bool write_proc_file(const char* path, const std::string& text) {
    std::ofstream out(path);
    out << text;
    return static_cast<bool>(out.flush());
}

// Empty when this process now has a private mount namespace, else why not.
inline std::string enter_private_mount_namespace() {
    static std::string outcome = [] {
        const uid_t uid = ::geteuid();
        const gid_t gid = ::getegid();
        if (uid == 0) {
            if (::unshare(CLONE_NEWNS) != 0) return std::string("unshare(CLONE_NEWNS): ") + std::strerror(errno);
        } else {
            if (::unshare(CLONE_NEWUSER | CLONE_NEWNS) != 0)
                return std::string("not root, and unshare(CLONE_NEWUSER | CLONE_NEWNS): ") + std::strerror(errno);
            if (!write_proc_file("/proc/self/setgroups", "deny") ||
                !write_proc_file("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1") ||
                !write_proc_file("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1"))
                return std::string("cannot write the user namespace's id maps");
        }
        // Mounts made from here on stay in this namespace.
        if (::mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0)
            return std::string("making / private: ") + std::strerror(errno);
        return std::string();
    }();
    return outcome;
}

}  // namespace detail

/// Mounts a tmpfs of `bytes` (rounded up to whole pages by the kernel; never 0, which tmpfs reads
/// as "no limit") at `dir`, created if missing. Returns empty on success, else the reason.
inline std::string mount_small_tmpfs(const std::filesystem::path& dir, std::size_t bytes) {
    if (bytes == 0) return "a tmpfs of 0 bytes has no size limit";
    if (std::string why = detail::enter_private_mount_namespace(); !why.empty()) return why;
    std::error_code ec;
    std::filesystem::create_directories(dir, ec);
    if (ec) return "creating " + dir.string() + ": " + ec.message();
    const std::string options = "size=" + std::to_string(bytes);
    if (::mount("tmpfs", dir.c_str(), "tmpfs", MS_NOSUID | MS_NODEV, options.c_str()) != 0)
        return "mount -t tmpfs -o " + options + " " + dir.string() + ": " + std::strerror(errno);
    return std::string();
}

/// A tmpfs at `dir` with exactly `free_pages` pages (getpagesize() bytes each; tmpfs counts
/// whole pages) left free: one more page is mounted and taken by the file `dir`/filler.
/// Returns empty on success, else the reason.
inline std::string mount_tmpfs_with_free_pages(const std::filesystem::path& dir, std::size_t free_pages) {
    const auto page = static_cast<std::size_t>(::getpagesize());
    if (std::string why = mount_small_tmpfs(dir, (free_pages + 1) * page); !why.empty()) return why;
    std::ofstream filler(dir / "filler", std::ios::binary);
    filler << std::string(page, 'f');
    if (!filler.flush()) return "cannot write the filler page in " + dir.string();
    return std::string();
}

}  // namespace flexloc::testing
