#!/bin/bash
# usage: measure.sh BIN: for each operation, the callgrind instruction totals of N = 10,000
# and N = 0 calls, their difference, the instructions per call and the digest of the final
# estimate (equal digests: bit-identical results).
BIN=$1
for op in predict_with_q predict update update_sequential; do
  a=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null $BIN $op 0 2>&1 | grep -o 'Collected : [0-9]*' | grep -o '[0-9]*')
  b=$(valgrind --tool=callgrind --callgrind-out-file=/dev/null $BIN $op 10000 2>&1 | grep -o 'Collected : [0-9]*' | grep -o '[0-9]*')
  d=$($BIN $op 10000 | awk '{print $4}')
  echo "$op $(( b - a )) $(echo "scale=1; ($b - $a)/10000" | bc) digest $d"
done
