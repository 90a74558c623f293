
${PROTOTYPE} {
  return ${FUNCTION}(${ARGS});
}
