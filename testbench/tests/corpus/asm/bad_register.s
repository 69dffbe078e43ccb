  add $1, $16, $3
 halt
