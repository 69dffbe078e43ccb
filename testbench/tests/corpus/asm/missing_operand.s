  add $1, $2
 halt
