    <root BTCPP_format="4">
       <BehaviorTree>
          <IfThenElse>
            <AlwaysSuccess/>
            <TestA/>
            <TestB/>
            <TestC/>
          </IfThenElse>
       </BehaviorTree>
    </root>
