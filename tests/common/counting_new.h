#pragma once
// A global operator new that counts (tests/common/counting_new.cpp): linked into a test program, it replaces
// new everywhere in that program, so that a test can check that a 250 Hz tick allocates nothing
// (ARCHITECTURE.md). Link it only into programs of their own.

namespace clearview::test {

/// Heap allocations (calls of operator new) in this program so far.
long heapAllocations();

}  // namespace clearview::test
