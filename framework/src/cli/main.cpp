#include <cstdio>
int main() { std::puts("flexloc: under construction"); return 1; }
