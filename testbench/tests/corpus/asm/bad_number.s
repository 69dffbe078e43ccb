  addi $1, $0, 0x1g
 halt
