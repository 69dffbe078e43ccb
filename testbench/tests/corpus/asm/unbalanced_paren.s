  addi $1, $0, (1+2
 halt
