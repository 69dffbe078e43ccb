  addi $1, $0, 1 << 70
 halt
