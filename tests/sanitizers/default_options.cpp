// The sanitizers' run-time options, compiled into every program of a sanitizer build
// (CLEARVIEW_SANITIZE, docs/sanitizers.md), so that ctest, the command-line tests and a user's shell
// all run with the same ones and no environment variable is needed.
//
// Exit code 99 for every finding: the command-line tests expect 1 for run-time failures and 2 for bad
// input, and LeakSanitizer's default (1) let leaks pass as an expected failure.
//
// The suppressions name third-party leaks that are not ours (each measured, with its cause):
// - libgphoto2: cv::VideoCapture::open probes the gphoto2 backend for a file that does not exist
//   (vision.camera set to a missing file) and libgphoto2 keeps its port list for the process's life.
// - vpImageIo::read on a truncated PNG: ViSP's PNG reader does not free what it allocated when the
//   decoder fails (311 040 bytes measured in issue 29, all under vpImageIo::read).
// ThreadSanitizer:
// - libgdal: a lock-order inversion between two of GDAL's own mutexes (CPLCreateOrAcquireMutexEx, then
//   CPLAcquireMutex), taken inside OpenCV's image writing under vpVideoWriter::saveFrame on the output
//   thread (Recording::add); GDAL is not instrumented and no lock of ours is held there.
// Nothing else: our threads (the output ring, the vision thread, the Falcon's I/O thread, the EGM driver)
// pass without a suppression.

extern "C" {

const char* __asan_default_options() {
  // Whole stacks for every allocation (slower): with the fast unwinder a leak's stack stopped inside
  // libusb and an unloaded plugin, short of libgphoto2, and its suppression did not match.
  return "exitcode=99:detect_leaks=1:strict_string_checks=1:fast_unwind_on_malloc=0";
}

const char* __ubsan_default_options() {
  return "exitcode=99:print_stacktrace=1:halt_on_error=1";
}

const char* __lsan_default_options() {
  return "exitcode=99";
}

const char* __lsan_default_suppressions() {
  return "leak:libgphoto2\n"
         "leak:libgphoto2_port\n"
         "leak:vpImageIo::read\n";
}

const char* __tsan_default_options() {
  return "exitcode=99:halt_on_error=1:second_deadlock_stack=1";
}

const char* __tsan_default_suppressions() {
  return "deadlock:libgdal.so\n";
}

}  // extern "C"
