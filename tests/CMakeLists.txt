# Every test runs through CTest. One folder per component under test.
