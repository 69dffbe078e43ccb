// sample.s: every TinyRISC instruction, including the source's MorphoSys snippets.
// Assemble with the contexts (which predefines __ctx_row_base, __ctx_row_words,
// __ctx_col_base, __ctx_col_words):
//   morpho asm kernels/asm/sample.s --contexts kernels/asm/sample.ctx -o build/sample.hex
// Layout (MuLate's): program at 0, contexts at 0x64, data at 0x1f4.
// Comments: // or ; to the end of the line.

        .equ DATA, 0x1f4            ; data area
        .equ NWORDS, 28
        .entry main

main:   addi $15, $0, __ctx_row_base
        ldctx $15,0,0,0,384         // source: 48 contexts x 8 rows of the row block
        addi $13, $0, __ctx_col_base
        ldctx $13,0,col,0,__ctx_col_words
        li $14, DATA                // lui + ori
        addi $5, $0, 0              // FB entry 0
        ldfb $14,0,0,$5,28          // source: 28 words into FB set 0, bank 0, entry $5
        ldfb $14,1,1,$5,NWORDS
        dwait
        cbcast 0,0,0,2              // source: every row runs its context 2
        sbcb 0,0,0,1,0,0,16         // source: context 1 with FB[0][0][16] on bus A
        sbcb 3,1,1,1,1,1,8,2        // column 3 only, bank 1, one datum per cell
        dbcb 0,0,0,3,0,0,1          // both banks, one datum per row
        cbcast 0,0,1,0              // column block, every column
        cbcast 2,1,0,39             // row 2 only
        wfbi 0,0,1,0,64             // row 0's outputs to FB set 1, bank 0, entries 64..71
        addi $6, $0, 72
        wfb 1,row,1,1,$6            // row 1's outputs to FB set 1, bank 1, entries 72..79
        stfb $14,1,0,$5,8           // FB set 1, bank 0 back to memory
        rcrisc $7,0,0               // OUT of cell (0, 0)
        rcawk $8                    // awake cells
        zclr $0                     // Z-buffer to farthest, colour black
        zrdz $9,$5
        zrdc $10,$5

        // ALU, R form
        add $1, $7, $8
        sub $2, $1, $8
        and $3, $1, $2
        or $3, $3, $2
        xor $3, $3, $1
        nor $4, $3, $0
        addi $11, $0, 3
        sll $4, $4, $11
        srl $4, $4, $11
        sra $4, $4, $11
        slt $12, $1, $2
        sltu $12, $1, $2
        mul $12, $1, $2

        // ALU, I form
        andi $1, $1, 0xff
        ori $1, $1, 0x100
        xori $1, $1, 0b1010
        slli $1, $1, 4
        srli $1, $1, 2
        srai $1, $1, 1
        slti $2, $1, -1
        sltiu $2, $1, 100
        lui $3, 0xdead

        // memory
        sw $1, 0($14)
        lw $2, 0($14)
        sw $3, result               // absolute address: result($0)

        // control: a countdown loop, a taken and an untaken branch, calls
        addi $1, $0, 4
loop:   addi $1, $1, -1
        bne $1, $0, loop
        beq $1, $0, skip
        nop                         // skipped
skip:   blt $1, $0, main            // not taken: 0 < 0 is false
        bge $0, $1, calls           // taken
        halt
calls:  jal sub                     // links $15
        jal $12, sub2
        j done
sub:    jr $15
sub2:   jr r12                      // rN is accepted too
done:   halt

        .org DATA
data:   .word 1, 2, 3, -1, 0x7fffffff, data, NWORDS * 2
        .space NWORDS - 7
result: .word 0
