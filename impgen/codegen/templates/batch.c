
${PROTOTYPE} {
  int k, failed = 0;
  for (k = 0; k < count; ++k) {
    status[k] = ${FUNCTION}(${ARGS});
    failed += status[k] != 0;
  }
  return failed;
}
