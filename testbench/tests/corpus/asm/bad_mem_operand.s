  lw $1, 4($x)
 halt
