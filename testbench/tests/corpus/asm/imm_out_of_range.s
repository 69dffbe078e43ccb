  addi $1, $0, 40000
 halt
